import numpy as np
import pytest

from tcpa.fem.elements import element_type, quadrature, reference_nodes


@pytest.mark.parametrize("kind", ["hexahedron20", "wedge15"])
def test_nodal_basis_and_partition_of_unity(kind):
    et = element_type(kind)
    N, dN = et.shape(reference_nodes(kind))
    assert np.allclose(N, np.eye(et.n_nodes), atol=1e-12)
    pts = np.random.default_rng(0).uniform(0, 0.4, (10, 3))
    N, dN = et.shape(pts)
    assert np.allclose(N.sum(axis=1), 1.0)
    assert np.allclose(dN.sum(axis=1), 0.0, atol=1e-12)
    # quadratic fields are reproduced exactly: Σ N_a f(x_a) = f(x)
    f = lambda x: 1 + x[:, 0] - 2 * x[:, 1] ** 2 + 0.5 * x[:, 0] * x[:, 2] + x[:, 2] ** 2  # noqa: E731
    assert np.allclose(N @ f(reference_nodes(kind)), f(pts))


def test_shape_gradient_matches_finite_difference():
    for kind in ("hexahedron20", "wedge15"):
        et = element_type(kind)
        x = np.array([[0.21, 0.13, -0.3]])
        _, dN = et.shape(x)
        h = 1e-6
        for d in range(3):
            e = np.zeros(3)
            e[d] = h
            fd = (et.shape(x + e)[0] - et.shape(x - e)[0]) / (2 * h)
            assert np.allclose(fd, dN[:, :, d], atol=1e-8)


@pytest.mark.parametrize("kind,volume", [("hexahedron20", 8.0), ("wedge15", 1.0)])
@pytest.mark.parametrize("integration", ["full", "reduced"])
def test_quadrature_volume_and_exactness(kind, volume, integration):
    P, W = quadrature(kind, integration)
    assert W.sum() == pytest.approx(volume)
    # degree 2 in each variable is exact for both rules
    if kind == "hexahedron20":
        exact = 8.0 / 9.0  # ∫ x² y² over [-1,1]^2 × ∫1 dz = (2/3)(2/3)(2)
        assert (W * P[:, 0] ** 2 * P[:, 1] ** 2).sum() == pytest.approx(exact)
    else:
        exact = 2 * (1 / 12)  # ∫_tri r² = 1/12, × ∫ dz = 2
        assert (W * P[:, 0] ** 2).sum() == pytest.approx(exact)
