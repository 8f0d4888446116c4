"""Patch test, objectivity, free thermal expansion and tangent vs finite differences."""

import numpy as np
import pytest

from tcpa.config import Config
from tcpa.fem.model import green_thermal_strain
from tcpa.materials import fiber_material
from tcpa.orientation import rotate_stiffness, rotate_strain, stress_rotation

from tests.support import assemble_global, blocks_of


def _random_rotation(seed):
    Q = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))[0]
    return Q * np.sign(np.linalg.det(Q))


def _material(block, T=80.0, eps=None, seed=3):
    """Uniform rotated nylon: C (ne,nq,6,6), Eth (ne,nq,6), frame Q."""
    ne, nq = block.shape
    Q = np.broadcast_to(_random_rotation(seed), (ne * nq, 3, 3))
    fib = fiber_material(Config())
    C = rotate_stiffness(stress_rotation(Q), fib.stiffness(T)).reshape(ne, nq, 6, 6)
    e = np.zeros(3) if eps is None else green_thermal_strain(eps)
    E = rotate_strain(Q, e).reshape(ne, nq, 6)
    return np.ascontiguousarray(C), np.ascontiguousarray(E), Q[0]


@pytest.mark.parametrize("which", ["helix_mesh", "straight_mesh"])
def test_patch_homogeneous_deformation_has_no_interior_forces(which, request):
    centerline, mesh = request.getfixturevalue(which)
    blocks = blocks_of(mesh)
    A = np.array([[0.02, -0.01, 0.03], [0.015, -0.02, 0.01], [-0.01, 0.025, 0.04]])
    u = mesh.nodes @ A.T
    F = np.eye(3) + A
    f = np.zeros(3 * len(mesh.nodes))
    for b in blocks:
        C, E, _ = _material(b)
        fb, _, _ = assemble_global(b, u, C, E, len(mesh.nodes))
        f += fb
    f = f.reshape(-1, 3)
    # nodes on the outer surface carry traction; strictly interior nodes must carry none
    radial = np.abs(np.linalg.norm(mesh.nodes - centerline.section_to_space(
        mesh.node_param, 0 * mesh.node_param, 0 * mesh.node_param), axis=1) - 0.5) > 1e-9
    ends = np.zeros(len(mesh.nodes), bool)
    ends[mesh.node_groups["top"]] = ends[mesh.node_groups["bottom"]] = True
    interior = radial & ~ends
    assert interior.sum() > 20
    scale = np.abs(f).max()
    assert scale > 1e-3
    assert np.abs(f[interior]).max() < 1e-10 * scale
    # and the total force vanishes (self-equilibrated uniform stress)
    assert np.abs(f.sum(axis=0)).max() < 1e-10 * scale


def test_objectivity_rigid_rotation_gives_zero_stress(helix_mesh):
    _, mesh = helix_mesh
    R = _random_rotation(7)
    u = mesh.nodes @ R.T - mesh.nodes
    for b in blocks_of(mesh):
        C, E, _ = _material(b)
        fb, fe, _ = assemble_global(b, u, C, E, len(mesh.nodes))
        assert np.abs(fe).max() < 1e-10


@pytest.mark.parametrize("convention", ["integral", "secant"])
def test_free_thermal_expansion_of_rotated_anisotropic_material(helix_mesh, convention):
    _, mesh = helix_mesh
    fib = fiber_material(Config())
    T = 122.0
    eps = fib.thermal_strains(T, 23.0, convention, 23.0)
    for b in blocks_of(mesh):
        C, E, Q = _material(b, T, eps)
        U = Q @ np.diag(1 + eps) @ Q.T  # the free stretch, exactly 1 + ε along each material axis
        u = mesh.nodes @ U.T - mesh.nodes
        fb, fe, _ = assemble_global(b, u, C, E, len(mesh.nodes))
        assert np.abs(fe).max() < 1e-10
        # and a wrong expansion is not stress free
        fb, fe, _ = assemble_global(b, 0.5 * u, C, E, len(mesh.nodes))
        assert np.abs(fe).max() > 1e-4


def test_element_tangent_matches_central_differences(helix_mesh):
    _, mesh = helix_mesh
    rng = np.random.default_rng(11)
    u = 0.05 * rng.normal(size=mesh.nodes.shape)
    for b in blocks_of(mesh):
        fib = fiber_material(Config())
        C, E, _ = _material(b, 60.0, fib.thermal_strains(60.0, 23.0, "integral", 23.0))
        _, fe, Ke = assemble_global(b, u, C, E, len(mesh.nodes), want_tangent=True)
        e = 0
        nodes = b.conn[e]
        h = 1e-6
        fd = np.empty_like(Ke[e])
        for j in range(3 * len(nodes)):
            up, um = u.copy(), u.copy()
            up[nodes[j // 3], j % 3] += h
            um[nodes[j // 3], j % 3] -= h
            _, fp, _ = assemble_global(b, up, C, E, len(mesh.nodes))
            _, fm, _ = assemble_global(b, um, C, E, len(mesh.nodes))
            fd[:, j] = (fp[e] - fm[e]) / (2 * h)
        assert np.linalg.norm(fd - Ke[e]) < 1e-6 * np.linalg.norm(Ke[e])
        assert np.allclose(Ke[e], Ke[e].T)


def _tensor(v):
    """Symmetric 3x3 tensor from a Voigt strain with engineering shears."""
    return np.array([[v[0], v[5] / 2, v[4] / 2], [v[5] / 2, v[1], v[3] / 2], [v[4] / 2, v[3] / 2, v[2]]])


def test_gradient_split_forces_match_closed_form(straight_mesh):
    """CalculiX 2.20's thermal kinematics: P = F · C : E(F - ε), nodal force ∫ P ∇N dV."""
    _, mesh = straight_mesh
    fib = fiber_material(Config())
    eps = fib.thermal_strains(122.0, 23.0, "secant", 23.0)
    A = np.array([[0.02, -0.01, 0.03], [0.015, -0.02, 0.01], [-0.01, 0.025, 0.04]])
    u = mesh.nodes @ A.T
    F = np.eye(3) + A
    for b in blocks_of(mesh):
        ne, nq = b.shape
        Q = np.broadcast_to(_random_rotation(5), (ne * nq, 3, 3))
        C = np.ascontiguousarray(rotate_stiffness(stress_rotation(Q), fib.stiffness(122.0))
                                 .reshape(ne, nq, 6, 6))
        E = np.ascontiguousarray(rotate_strain(Q, eps).reshape(ne, nq, 6))
        _, fe, _ = assemble_global(b, u, C, E, len(mesh.nodes), gradient_split=True)
        Fe = F - _tensor(E[0, 0])
        Ee = 0.5 * (Fe.T @ Fe - np.eye(3))
        S = _tensor(C[0, 0] @ np.array([Ee[0, 0], Ee[1, 1], Ee[2, 2], 2 * Ee[1, 2], 2 * Ee[0, 2],
                                        2 * Ee[0, 1]]) * np.array([1, 1, 1, 2, 2, 2]))
        P = F @ S
        expected = np.einsum("ij,eqaj,eq->eai", P, b.dN, b.wdet).reshape(ne, -1)
        assert np.abs(fe - expected).max() < 1e-10 * np.abs(expected).max()
        # it differs from tcpa's objective additive split by far more than round-off
        E_add = np.ascontiguousarray(rotate_strain(Q, green_thermal_strain(eps)).reshape(ne, nq, 6))
        _, fa, _ = assemble_global(b, u, C, E_add, len(mesh.nodes))
        assert np.abs(fa - fe).max() > 1e-3 * np.abs(expected).max()


def test_gradient_split_tangent_is_the_unsymmetric_jacobian(helix_mesh):
    _, mesh = helix_mesh
    rng = np.random.default_rng(12)
    u = 0.05 * rng.normal(size=mesh.nodes.shape)
    fib = fiber_material(Config())
    b = blocks_of(mesh)[0]
    C, E, _ = _material(b, 100.0)
    ne, nq = b.shape
    Q = np.broadcast_to(_random_rotation(3), (ne * nq, 3, 3))
    E = np.ascontiguousarray(rotate_strain(Q, fib.thermal_strains(100.0, 23.0, "secant", 23.0))
                             .reshape(ne, nq, 6))
    _, fe, Ke = assemble_global(b, u, C, E, len(mesh.nodes), True, True)
    e, h = 0, 1e-6
    nodes = b.conn[e]
    fd = np.empty_like(Ke[e])
    for j in range(3 * len(nodes)):
        up, um = u.copy(), u.copy()
        up[nodes[j // 3], j % 3] += h
        um[nodes[j // 3], j % 3] -= h
        fd[:, j] = (assemble_global(b, up, C, E, len(mesh.nodes), gradient_split=True)[1][e]
                    - assemble_global(b, um, C, E, len(mesh.nodes), gradient_split=True)[1][e]) / (2 * h)
    assert np.linalg.norm(fd - Ke[e]) < 1e-6 * np.linalg.norm(Ke[e])
    # the law is not conservative: the exact Jacobian is not symmetric
    assert np.linalg.norm(fd - fd.T) > 1e-4 * np.linalg.norm(fd)


def test_the_dof_pattern_and_its_parts_are_those_of_the_sparse_matrix_operations():
    import scipy.sparse as sp

    from tcpa.fem.kernel import dof_pattern, pattern_parts, position_map

    rng = np.random.default_rng(11)
    nn = 40
    r, c = rng.integers(0, nn, 300), rng.integers(0, nn, 300)
    A = sp.csr_matrix((np.ones(600, dtype=np.int8), (np.r_[r, c, np.arange(nn)][:600],
                                                    np.r_[c, r, np.arange(nn)][:600])), shape=(nn, nn))
    A = (A + A.T + sp.eye(nn, dtype=np.int8)).tocsr()
    A.sum_duplicates()
    indptr, indices = dof_pattern(A.indptr.astype(np.int64), A.indices.astype(np.int64))
    K = sp.kron(A, np.ones((3, 3), dtype=np.int8), format="csr")
    K.sort_indices()
    assert np.array_equal(indptr, K.indptr) and np.array_equal(indices, K.indices)
    held = np.zeros(3 * nn, dtype=bool)
    held[rng.choice(3 * nn, 7, replace=False)] = True
    upper, upper_indptr, upper_indices, held_pos, held_diag = pattern_parts(indptr, indices, held)
    row = np.repeat(np.arange(3 * nn), np.diff(indptr))
    U = sp.triu(K).tocsr()
    assert np.array_equal(upper, np.flatnonzero(indices >= row))
    assert np.array_equal(upper_indptr, U.indptr) and np.array_equal(upper_indices, U.indices)
    assert np.array_equal(held_pos, np.flatnonzero(held[row] | held[indices]))
    assert np.array_equal(held_diag, np.flatnonzero(held[row] & (row == indices)))
    # a pattern holding K's: each of K's entries found at its place in the larger pattern
    B = (A + sp.random(nn, nn, 0.05, random_state=3, format="csr") > 0).astype(np.int8).tocsr()
    B.sum_duplicates()
    big_ptr, big_idx = dof_pattern(B.indptr.astype(np.int64), B.indices.astype(np.int64))
    moved = position_map(indptr, indices, big_ptr, big_idx)
    assert moved[-1] == -1 and len(big_idx) > len(indices)
    assert np.array_equal(big_idx[moved[:-1]], indices) and np.array_equal(
        np.searchsorted(big_ptr, moved[:-1], side="right") - 1, row)
