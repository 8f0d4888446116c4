"""tcpa.geometry against closed forms: the helix c(θ) = (R cos θ, h R sin θ, p θ / 2π), its speed
and length, its Frenet frame (tangent, principal normal towards the axis, binormal t × n) with
curvature R / (R² + k²) and torsion h k / (R² + k²), the normal cross-section and the closest
point; the straight fiber along +z."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tcpa.geometry import Helix, Straight

R, P = 2.175, 4.57  # mm: the default coil radius and pitch
K = P / (2 * math.pi)
MIRROR = np.diag([1.0, -1.0, 1.0])  # y → -y maps the right-handed helix onto the left-handed one


def helix(h=1, turns=2.5):
    return Helix(R, P, h, turns)


THETA = np.linspace(-1.0, 4 * math.pi + 0.3, 37)


@pytest.mark.parametrize("h", [1, -1])
def test_points_at_quarter_half_and_full_turns(h):
    c = helix(h)
    expected = {0.0: (R, 0.0, 0.0), math.pi / 2: (0.0, h * R, P / 4), math.pi: (-R, 0.0, P / 2),
                3 * math.pi / 2: (0.0, -h * R, 3 * P / 4), 2 * math.pi: (R, 0.0, P),
                5 * math.pi: (-R, 0.0, 2.5 * P)}
    for theta, x in expected.items():
        np.testing.assert_allclose(c.point(theta), x, atol=1e-12)


def test_point_closed_form_and_shape():
    c = helix(-1)
    th = THETA.reshape(37, 1) * np.ones((1, 2))
    X = c.point(th)
    assert X.shape == (37, 2, 3)
    np.testing.assert_allclose(X[..., 0], R * np.cos(th), atol=1e-13)
    np.testing.assert_allclose(X[..., 1], -R * np.sin(th), atol=1e-13)
    np.testing.assert_allclose(X[..., 2], P * th / (2 * math.pi), atol=1e-13)
    # every point on the cylinder of radius R
    np.testing.assert_allclose(np.hypot(X[..., 0], X[..., 1]), R, rtol=1e-14)


def test_right_handed_helix_turns_counterclockwise_seen_from_above():
    """Right-handed: rising along +z the point turns counterclockwise (+φ) about +z."""
    for h in (1, -1):
        x0, x1 = helix(h).point(0.0), helix(h).point(0.1)
        dphi = math.atan2(x1[1], x1[0]) - math.atan2(x0[1], x0[0])
        assert x1[2] > x0[2]
        assert np.sign(dphi) == h


@pytest.mark.parametrize("turns", [0.25, 1.0, 2.5])
def test_speed_param_end_and_length(turns):
    c = Helix(R, P, 1, turns)
    assert c.k == pytest.approx(K, rel=1e-15)
    assert c.param_end == pytest.approx(2 * math.pi * turns, rel=1e-15)
    assert c.speed == pytest.approx(math.sqrt(R**2 + K**2), rel=1e-15)
    per_turn = math.sqrt((2 * math.pi * R) ** 2 + P**2)  # the unrolled turn: a right triangle
    assert c.speed * 2 * math.pi == pytest.approx(per_turn, rel=1e-14)
    assert c.fiber_length == pytest.approx(turns * per_turn, rel=1e-14)
    # the polyline through many points converges to the arc length from below
    m = 20000
    X = c.point(np.linspace(0.0, c.param_end, m + 1))
    poly = np.linalg.norm(np.diff(X, axis=0), axis=1).sum()
    dth = c.param_end / m  # every chord: 2R sin(Δθ/2) across, k Δθ up
    assert poly == pytest.approx(m * math.hypot(2 * R * math.sin(dth / 2), K * dth), rel=1e-12)
    assert poly < c.fiber_length
    assert poly == pytest.approx(c.fiber_length, rel=1e-7)


def test_speed_is_derivative_norm():
    c = helix(1)
    d = 1e-6
    dc = (c.point(THETA + d) - c.point(THETA - d)) / (2 * d)
    np.testing.assert_allclose(np.linalg.norm(dc, axis=-1), c.speed, rtol=1e-9)


@pytest.mark.parametrize("h", [1, -1])
def test_tangent_is_unit_derivative_of_the_point(h):
    c = helix(h)
    t, n, b = c.frame(THETA)
    assert t.shape == n.shape == b.shape == (len(THETA), 3)
    np.testing.assert_allclose(np.linalg.norm(t, axis=-1), 1.0, rtol=1e-14)
    d = 1e-6
    dc = (c.point(THETA + d) - c.point(THETA - d)) / (2 * d)
    np.testing.assert_allclose(t, dc / c.speed, atol=1e-9)
    # closed form: t = (-R sin θ, h R cos θ, k) / sqrt(R² + k²); rising, at the helix angle atan(p/2πR)
    np.testing.assert_allclose(t[:, 2], K / math.hypot(R, K), rtol=1e-14)
    np.testing.assert_allclose(np.arcsin(t[:, 2]), math.atan(P / (2 * math.pi * R)), rtol=1e-13)


@pytest.mark.parametrize("h", [1, -1])
def test_frame_is_orthonormal_and_right_handed(h):
    t, n, b = helix(h).frame(THETA)
    Q = np.stack([t, n, b], axis=-1)  # columns t, n, b
    np.testing.assert_allclose(np.einsum("...ki,...kj->...ij", Q, Q), np.broadcast_to(np.eye(3), Q.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(Q), 1.0, rtol=1e-13)
    np.testing.assert_allclose(np.cross(t, n), b, atol=1e-14)
    np.testing.assert_allclose(np.cross(n, b), t, atol=1e-14)  # (n, b, t) right-handed, as documented


@pytest.mark.parametrize("h", [1, -1])
def test_normal_points_at_the_axis(h):
    c = helix(h)
    n = c.frame(THETA)[1]
    X = c.point(THETA)
    axis_dir = -X[:, :2] / R  # horizontal unit vector from the point to the z axis
    np.testing.assert_allclose(n[:, :2], axis_dir, atol=1e-14)
    np.testing.assert_allclose(n[:, 2], 0.0, atol=1e-15)


@pytest.mark.parametrize("h", [1, -1])
def test_frenet_formulas_curvature_and_signed_torsion(h):
    """dt/ds = κ n, dn/ds = -κ t + τ b, db/ds = -τ n with κ = R/(R²+k²), τ = h k/(R²+k²):
    a right-handed helix has positive torsion, so n is the principal normal and b = t × n."""
    c = helix(h)
    kappa, tau = R / (R**2 + K**2), h * K / (R**2 + K**2)
    d = 1e-5
    dds = [(p - m) / (2 * d * c.speed) for p, m in zip(c.frame(THETA + d), c.frame(THETA - d))]
    t, n, b = c.frame(THETA)
    np.testing.assert_allclose(dds[0], kappa * n, atol=1e-8)
    np.testing.assert_allclose(dds[1], -kappa * t + tau * b, atol=1e-8)
    np.testing.assert_allclose(dds[2], -tau * n, atol=1e-8)


def test_left_and_right_handed_mirror_each_other():
    r, l = helix(1), helix(-1)
    np.testing.assert_allclose(l.point(THETA), r.point(THETA) @ MIRROR, atol=1e-14)
    (tr, nr, br), (tl, nl, bl) = r.frame(THETA), l.frame(THETA)
    np.testing.assert_allclose(tl, tr @ MIRROR, atol=1e-14)
    np.testing.assert_allclose(nl, nr @ MIRROR, atol=1e-14)
    # a mirror reverses the cross product: b = t × n picks up det(M) = -1
    np.testing.assert_allclose(bl, -(br @ MIRROR), atol=1e-14)
    # and the two are different curves (h matters)
    assert np.abs(l.point(THETA) - r.point(THETA)).max() > R


@pytest.mark.parametrize("h", [1, -1])
def test_section_to_space(h):
    c = helix(h)
    rng = np.random.default_rng(1)
    th = rng.uniform(0, c.param_end, 50)
    s1, s2 = rng.uniform(-0.5, 0.5, 50), rng.uniform(-0.5, 0.5, 50)
    X = c.section_to_space(th, s1, s2)
    t, n, b = c.frame(th)
    d = X - c.point(th)
    np.testing.assert_allclose(np.einsum("ij,ij->i", d, t), 0.0, atol=1e-14)  # in the normal plane
    np.testing.assert_allclose(np.einsum("ij,ij->i", d, n), s1, atol=1e-14)
    np.testing.assert_allclose(np.einsum("ij,ij->i", d, b), s2, atol=1e-14)
    # s1 along n, towards the axis: a point (s1, 0) is at radius R - s1 and the centerline's height
    Y = c.section_to_space(th, s1, np.zeros(50))
    np.testing.assert_allclose(np.hypot(Y[:, 0], Y[:, 1]), R - s1, rtol=1e-13)
    np.testing.assert_allclose(Y[:, 2], K * th, atol=1e-13)


@pytest.mark.parametrize("h", [1, -1])
def test_closest_param_recovers_the_section_parameter(h):
    c = helix(h)
    rng = np.random.default_rng(2)
    th = rng.uniform(0, c.param_end, 200)
    rho, phi = 0.5 * np.sqrt(rng.uniform(0, 1, 200)), rng.uniform(0, 2 * math.pi, 200)
    X = c.section_to_space(th, rho * np.cos(phi), rho * np.sin(phi))
    guess = th + rng.uniform(-0.2, 0.2, 200)
    q = c.closest_param(X, guess)
    np.testing.assert_allclose(q, th, atol=1e-10)
    assert guess.shape == (200,) and not np.array_equal(q, guess)  # the guess is not overwritten
    # and q is a minimum of the distance: nearby parameters are farther
    dist = lambda p: np.linalg.norm(X - c.point(p), axis=-1)  # noqa: E731
    assert np.all(dist(q) <= dist(q + 1e-3)) and np.all(dist(q) <= dist(q - 1e-3))


def test_straight_centerline():
    s = Straight(7.5)
    assert s.param_end == 7.5
    z = np.array([[0.0, 1.25], [3.0, 7.5]])
    X = s.point(z)
    assert X.shape == (2, 2, 3)
    np.testing.assert_array_equal(X[..., :2], 0.0)
    np.testing.assert_array_equal(X[..., 2], z)
    t, n, b = s.frame(z)
    for v, e in ((t, [0, 0, 1]), (n, [1, 0, 0]), (b, [0, 1, 0])):
        assert v.shape == (2, 2, 3)
        np.testing.assert_array_equal(v, np.broadcast_to(e, v.shape))
    np.testing.assert_array_equal(np.cross(t, n), b)  # right-handed like the helix's frame
    # the tangent is the derivative of the point
    np.testing.assert_allclose((s.point(z + 1e-3) - s.point(z)) / 1e-3, t, atol=1e-9)


def test_straight_section_and_closest_param():
    s = Straight(7.5)
    z = np.array([0.0, 2.0, 7.5])
    s1, s2 = np.array([0.3, -0.1, 0.0]), np.array([0.2, 0.4, -0.5])
    X = s.section_to_space(z, s1, s2)
    t, n, b = s.frame(z)
    np.testing.assert_allclose(X, s.point(z) + s1[:, None] * n + s2[:, None] * b, atol=1e-15)
    np.testing.assert_array_equal(X, [[0.3, 0.2, 0.0], [-0.1, 0.4, 2.0], [0.0, -0.5, 7.5]])
    np.testing.assert_array_equal(s.closest_param(X, np.zeros(3)), z)
    # beyond the ends the closest point is the end
    np.testing.assert_array_equal(s.closest_param(np.array([[0.1, 0, -1.0], [0, 0.2, 9.0]]), np.zeros(2)),
                                  [0.0, 7.5])


def test_helix_is_frozen():
    c = helix()
    with pytest.raises(AttributeError):
        c.radius = 1.0  # type: ignore[misc]
