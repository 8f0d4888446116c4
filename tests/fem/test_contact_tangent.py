"""The closed-form tangent of one contact pair (tcpa.fem.contact._kernels) against central
differences of the pair's force: quad8, quad9 and tri6 master faces, points in the blend zones,
frictionless, sticking and slipping; and the derivatives it is built from (the face shape
functions' third derivatives, the blending smoothstep's second)."""

import numpy as np
import pytest

from tcpa.fem.contact._kernels import pair_forces
from tcpa.fem.contact.law import blend_curvature, blend_weight, blend_weights
from tcpa.fem.elements import face_shape, face_third_into

QUAD8_REF = [[-1, -1], [1, -1], [1, 1], [-1, 1], [0, -1], [1, 0], [0, 1], [-1, 0]]
REFERENCE = {0: QUAD8_REF, 2: QUAD8_REF + [[0, 0]],
             1: [[0, 0], [1, 0], [0, 1], [0.5, 0], [0.5, 0.5], [0, 0.5]]}


@pytest.mark.parametrize("kind", [0, 1, 2])
def test_face_third_derivatives_match_finite_differences_of_the_second(kind):
    n = len(REFERENCE[kind])
    ddd = np.empty((n, 4))
    h = 1e-6
    for xi, eta in [(0.3, -0.2), (-0.7, 0.55), (0.1, 0.15)]:
        face_third_into(kind, xi, eta, ddd)
        dxx = (face_shape(kind, xi + h, eta, 0.0)[2] - face_shape(kind, xi - h, eta, 0.0)[2]) / (2 * h)
        dyy = (face_shape(kind, xi, eta + h, 0.0)[2] - face_shape(kind, xi, eta - h, 0.0)[2]) / (2 * h)
        # ξξξ, ξξη, ξηη, ηηη from ∂/∂ξ of (ξξ, ξη) and ∂/∂η of (ξη, ηη)
        assert np.allclose(ddd[:, 0], dxx[:, 0], atol=1e-7)
        assert np.allclose(ddd[:, 1], dxx[:, 1], atol=1e-7)
        assert np.allclose(ddd[:, 1], dyy[:, 0], atol=1e-7)
        assert np.allclose(ddd[:, 2], dyy[:, 1], atol=1e-7)
        assert np.allclose(ddd[:, 2], dxx[:, 2], atol=1e-7)
        assert np.allclose(ddd[:, 3], dyy[:, 2], atol=1e-7)
    if kind != 1:
        assert np.abs(ddd).max() > 0.4  # quad8 and quad9 have cubic terms


@pytest.mark.parametrize("open_", [False, True])
def test_blend_curvature_is_the_derivative_of_the_blend_slope(open_):
    h = 1e-7
    ts = np.linspace(-1.25, 1.25, 101)
    got = np.array([blend_curvature(t, 0.2, open_, open_) for t in ts])
    fd = np.array([(blend_weight(t + h, 0.2, open_, open_)[1]
                    - blend_weight(t - h, 0.2, open_, open_)[1]) / (2 * h) for t in ts])
    assert np.abs(got - fd).max() < 1e-5 * np.abs(fd).max()
    assert np.abs(fd).max() > 10.0


def _pair(kind, rng, xi_s):
    """A curved master face of kind near z = 0 and a quad8 slave face below it, their point at
    slave coordinates xi_s over a random spot of the master face, 1–3 µm deep."""
    ref = np.array(REFERENCE[kind], float)
    xm = np.c_[0.1 * ref, np.zeros(len(ref))]
    xm[:, 2] = 0.6 * xm[:, 0] ** 2 - 0.4 * xm[:, 0] * xm[:, 1] + 1e-3 * rng.normal(size=len(ref))
    xm[:, :2] += 1e-3 * rng.normal(size=(len(ref), 2))
    xs = np.c_[0.1 * np.array(QUAD8_REF, float)[:, ::-1], np.zeros(8)]
    xs += 1e-3 * rng.normal(size=xs.shape)
    phi = face_shape(0, xi_s[0], xi_s[1], 0.0)[0]
    return xs, xm, phi


def _forces(x, kind, phi, beta, mu, anchor, has, want_tangent):
    ns = 8
    nm = len(x) - ns
    nd = 3 * len(x)
    fe, Ke = np.zeros((1, nd)), np.zeros((1, nd, nd))
    wp, ao, so, wt = np.zeros(1), np.zeros((1, 2)), np.zeros(1, bool), np.zeros(1)
    x0 = 1.0 / 3.0 if kind == 1 else 0.0
    pair_forces(x, np.arange(ns)[None], (ns + np.arange(nm))[None], kind, np.zeros(1, np.int64),
                np.zeros(1, np.int64), phi[None], np.array([0.01]), np.array([[x0, x0]]), 1e4, 1e-3,
                beta, np.zeros((1, 4), bool), want_tangent, fe, Ke, wp, mu, 1e4, anchor,
                np.array([has]), ao, so, wt)
    return fe[0], Ke[0], wp[0], so[0], ao[0]


@pytest.mark.parametrize("kind", [0, 1, 2])
@pytest.mark.parametrize("friction", ["none", "stick", "slip"])
def test_a_pairs_tangent_is_the_derivative_of_its_force(kind, friction):
    rng = np.random.default_rng(7 + kind)
    beta = 0.0 if kind == 1 else 0.2  # tri6 faces are not blended
    spots = [(0.2, 0.3), (0.3, 0.2)] if kind == 1 else [(1.0, -0.3), (-0.97, 0.99), (0.1, 0.2)]
    mu = 0.0 if friction == "none" else 0.3
    weights = []
    for spot in spots:
        xs, xm, phi = _pair(kind, rng, (0.4, -0.5))
        m_at = face_shape(kind, spot[0], spot[1], 0.0)[0] @ xm
        xs += m_at - phi @ xs - [0.0, 0.0, 2e-3 * rng.uniform(0.5, 1.5)]
        x = np.vstack([xs, xm])
        # the closest point, then an anchor a little (stick) or far (slip) from it
        _, _, _, _, xi_star = _forces(x, kind, phi, beta, 0.0, np.zeros((1, 2)), False, False)
        offset = {"none": 0.0, "stick": 2e-4, "slip": 0.05}[friction]
        anchor = (xi_star + offset)[None]
        weights.append(blend_weights(xi_star[:1], xi_star[1:], beta, np.zeros((1, 4), bool))[0])
        f0, K, wp, slips, _ = _forces(x, kind, phi, beta, mu, anchor, mu > 0, True)
        assert wp > 0.0
        assert slips == (friction == "slip")
        h = 1e-7
        fd = np.empty_like(K)
        for j in range(x.size):
            e = np.zeros(x.size)
            e[j] = h
            fp = _forces(x + e.reshape(x.shape), kind, phi, beta, mu, anchor, mu > 0, False)[0]
            fm = _forces(x - e.reshape(x.shape), kind, phi, beta, mu, anchor, mu > 0, False)[0]
            fd[:, j] = (fp - fm) / (2 * h)
        assert np.abs(K - fd).max() < 1e-8 * np.abs(fd).max()  # differences: ~3e-10
    if kind != 1:  # the spots near the edges lie in the blend zones, one at a corner
        assert 0.0 < min(weights) < 0.5 and sum(w < 1.0 for w in weights) == 2
