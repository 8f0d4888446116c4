import math

import numpy as np
import pytest

from tcpa.geometry import Helix
from tcpa.materials import isotropic_compliance, stiffness_from_compliance, transversely_isotropic_compliance
from tcpa.orientation import material_frames, rotate_stiffness, rotate_strain, stress_rotation, twist_angle


def _points(h, n=50, seed=0):
    rng = np.random.default_rng(seed)
    th = rng.uniform(0, h.param_end, n)
    r, ph = 0.5 * np.sqrt(rng.uniform(0.01, 1, n)), rng.uniform(0, 2 * math.pi, n)
    X = h.section_to_space(th, r * np.cos(ph), r * np.sin(ph))
    return X, th + rng.normal(0, 0.05, n), r


def test_closest_point_is_the_sweep_parameter():
    h = Helix(1.68, 2.0, -1, 2.0)
    X, guess, r = _points(h)
    th = h.closest_param(X, guess)
    d = np.linalg.norm(X - h.point(th), axis=1)
    assert np.allclose(d, r, atol=1e-12)


def test_frames_orthonormal_right_handed_and_twist():
    h = Helix(1.68, 2.0, 1, 1.0)
    X, guess, r = _points(h)
    fr = material_frames(h, X, guess, 0.5, 42.0, +1, "continuous", np.ones(len(X), int), 5)
    Q = fr.Q
    assert np.allclose(np.einsum("nki,nkj->nij", Q, Q), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(Q), 1.0)
    assert np.allclose(fr.alpha, np.arctan(r / 0.5 * math.tan(math.radians(42))))
    t, _, _ = h.frame(h.closest_param(X, guess))
    assert np.allclose(np.einsum("ni,ni->n", Q[:, :, 0], t), np.cos(fr.alpha))


def test_twist_sign_gives_handedness_of_the_surface_helix():
    # s = +1: a1 = cos α t + sin α e_φ, e_φ = t × e_ρ: a right-handed helix about t
    h = Helix(1.68, 2.0, 1, 1.0)
    X = h.section_to_space(np.array([1.0]), np.array([0.5]), np.array([0.0]))
    for s in (+1, -1):
        fr = material_frames(h, X, np.array([1.0]), 0.5, 30.0, s, "mean", np.array([1]), 1)
        t, n, _ = h.frame(np.array([1.0]))
        e_rho = n  # the point is at s1 = r along n
        assert np.sign(np.dot(fr.Q[0, :, 0], np.cross(t[0], e_rho[0]))) == s


def test_sampling_mean_and_outer():
    assert twist_angle(0.5, 0.5, 42.0) == pytest.approx(math.radians(42.0))
    h = Helix(1.68, 2.0, 1, 1.0)
    X, guess, _ = _points(h, 5)
    ann = np.array([1, 2, 3, 4, 5])
    m = material_frames(h, X, guess, 0.5, 42.0, 1, "mean", ann, 5)
    o = material_frames(h, X, guess, 0.5, 42.0, 1, "outer", ann, 5)
    assert np.allclose(m.alpha, np.arctan((ann - 0.5) / 5 * math.tan(math.radians(42))))
    assert np.allclose(o.alpha, np.arctan(ann / 5 * math.tan(math.radians(42))))


def test_rotated_stiffness_energy_invariant_and_isotropic_invariant():
    rng = np.random.default_rng(1)
    Q = np.linalg.qr(rng.normal(size=(4, 3, 3)))[0]
    Q *= np.sign(np.linalg.det(Q))[:, None, None]
    Ts = stress_rotation(Q)
    Ciso = stiffness_from_compliance(isotropic_compliance(100.0, 0.3))
    assert np.allclose(rotate_stiffness(Ts, Ciso), Ciso)
    C = stiffness_from_compliance(transversely_isotropic_compliance(2390, 1290, 373, 0.4, 0.4))
    Cg = rotate_stiffness(Ts, C)
    # a strain diagonal in the local frame: the same energy in either frame
    el = np.array([1e-3, -2e-4, 5e-4])
    eg = rotate_strain(Q, el)
    e_loc = np.r_[el, 0, 0, 0]
    for n in range(4):
        assert eg[n] @ Cg[n] @ eg[n] == pytest.approx(e_loc @ C @ e_loc, rel=1e-12)
        # the local fiber axis picks up the local C11
        a1 = Q[n, :, 0]
        e_a1 = rotate_strain(Q[n:n + 1], np.array([1.0, 0, 0]))[0]
        assert np.allclose(e_a1[:3], a1**2)
