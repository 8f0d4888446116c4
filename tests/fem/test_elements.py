import numpy as np
import pytest

from tcpa.fem.elements import element_type, quadrature, reference_nodes


KINDS = ["hexahedron20", "wedge15", "hexahedron27", "wedge18", "tetra10"]


@pytest.mark.parametrize("kind", KINDS)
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
    for kind in KINDS:
        et = element_type(kind)
        x = np.array([[0.21, 0.13, 0.3]])
        _, dN = et.shape(x)
        h = 1e-6
        for d in range(3):
            e = np.zeros(3)
            e[d] = h
            fd = (et.shape(x + e)[0] - et.shape(x - e)[0]) / (2 * h)
            assert np.allclose(fd, dN[:, :, d], atol=1e-8)


@pytest.mark.parametrize("kind,volume", [("hexahedron20", 8.0), ("wedge15", 1.0), ("hexahedron27", 8.0),
                                         ("wedge18", 1.0)])
@pytest.mark.parametrize("integration", ["full", "reduced"])
def test_quadrature_volume_and_exactness(kind, volume, integration):
    P, W = quadrature(kind, integration)
    assert W.sum() == pytest.approx(volume)
    # degree 2 in each variable is exact for both rules
    if kind.startswith("hexahedron"):
        exact = 8.0 / 9.0  # ∫ x² y² over [-1,1]^2 × ∫1 dz = (2/3)(2/3)(2)
        assert (W * P[:, 0] ** 2 * P[:, 1] ** 2).sum() == pytest.approx(exact)
    else:
        exact = 2 * (1 / 12)  # ∫_tri r² = 1/12, × ∫ dz = 2
        assert (W * P[:, 0] ** 2).sum() == pytest.approx(exact)
        assert len(W) == (18 if integration == "full" else 12)


def _zero_modes(kind_or_mesh, integration):
    from tcpa.fem.assembly import quadrature_block
    from tcpa.materials import isotropic_compliance, stiffness_from_compliance
    from tests.support import assemble_global

    if isinstance(kind_or_mesh, str):
        X = reference_nodes(kind_or_mesh).copy()
        blocks = [quadrature_block(kind_or_mesh, np.arange(len(X))[None], X, np.zeros(len(X)), integration)]
    else:
        from tests.support import blocks_of

        X = kind_or_mesh.nodes
        blocks = blocks_of(kind_or_mesh, integration)
    K = np.zeros((3 * len(X), 3 * len(X)))
    for b in blocks:
        ne, nq = b.shape
        C = np.broadcast_to(stiffness_from_compliance(isotropic_compliance(100.0, 0.3)), (ne, nq, 6, 6)).copy()
        _, _, Ke = assemble_global(b, np.zeros_like(X), C, np.zeros((ne, nq, 6)), len(X), True)
        dofs = (3 * b.conn[:, :, None] + np.arange(3)).reshape(ne, -1)
        for e in range(ne):
            K[np.ix_(dofs[e], dofs[e])] += Ke[e]
    w = np.linalg.eigvalsh(K)
    return int((w < 1e-9 * w.max()).sum())


@pytest.mark.parametrize("kind,integration,expected", [
    ("hexahedron20", "full", 6), ("wedge15", "full", 6), ("wedge15", "reduced", 6), ("tetra10", "full", 6),
    ("hexahedron20", "reduced", 12),  # the 2x2x2 hexahedron's known spurious modes, alone ...
    ("hexahedron27", "full", 6), ("wedge18", "full", 6), ("wedge18", "reduced", 6),
])
def test_single_element_zero_energy_modes(kind, integration, expected):
    assert _zero_modes(kind, integration) == expected


def test_reduced_integration_mesh_has_only_rigid_modes(helix_mesh):
    # ... do not communicate: an assembled mesh has only the 6 rigid-body modes
    _, mesh = helix_mesh
    assert _zero_modes(mesh, "reduced") == 6


def test_tet_quadrature_integrates_quadratics():
    P, W = quadrature("tetra10", "full")
    assert W.sum() == pytest.approx(1 / 6)
    assert (W * P[:, 0] ** 2).sum() == pytest.approx(1 / 60)  # ∫ x² over the unit tetrahedron
    assert (W * P[:, 0] * P[:, 1]).sum() == pytest.approx(1 / 120)


def test_triquadratic_elements_reproduce_biquadratic_fields():
    # the 27- and 18-node spaces hold x² y² z² (hexahedron) and x² z², x y z² (wedge), which the
    # 20- and 15-node serendipity spaces do not
    pts = np.random.default_rng(1).uniform(0, 0.4, (10, 3))
    for kind, f in (("hexahedron27", lambda x: x[:, 0] ** 2 * x[:, 1] ** 2 * x[:, 2] ** 2),
                    ("wedge18", lambda x: x[:, 0] ** 2 * x[:, 2] ** 2 + x[:, 0] * x[:, 1] * x[:, 2] ** 2)):
        N, _ = element_type(kind).shape(pts)
        assert np.allclose(N @ f(reference_nodes(kind)), f(pts))
        serendipity = kind.replace("27", "20").replace("18", "15")
        N20, _ = element_type(serendipity).shape(pts)
        assert not np.allclose(N20 @ f(reference_nodes(serendipity)), f(pts))


def test_hex27_under_reduced_integration_has_spurious_modes():
    # why the config refuses mesh.element = 'hex27' with integration = 'reduced'
    assert _zero_modes("hexahedron27", "reduced") > 6
