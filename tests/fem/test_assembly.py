"""The constrained system: reduced tangent vs finite differences (rigid end with finite
rotation included), and a rigid end given a finite rotation carrying the body rigidly."""

import numpy as np
import pytest

from tcpa.config import Config, Solver
import scipy.sparse as sp

from tcpa.fem.assembly import (State, Structure, left_jacobian, rotation_matrix, rotation_vector,
                               transpose_positions)
from tcpa.fem.model import Equilibrium
from tcpa.solve.linear import LinearSolver
from tcpa.solve.newton import Timings, newton

from tests.fem.test_kernel import _material
from tests.support import TIGHT_NEWTON, blocks_of


def test_rotation_maps():
    psi = np.array([0.3, -1.1, 0.7])
    R = rotation_matrix(psi)
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(rotation_vector(R), psi)
    # d exp(ψ̂) = (J dψ)^ exp(ψ̂)
    d = np.array([0.2, 0.1, -0.3])
    h = 1e-6
    dR = (rotation_matrix(psi + h * d) - rotation_matrix(psi - h * d)) / (2 * h)
    w = left_jacobian(psi) @ d
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    assert np.allclose(dR, W @ R, atol=1e-8)


def _structure(mesh, clamp=True, fixed=(False, False, False, False, False, True)):
    blocks = blocks_of(mesh)
    ref = mesh.nodes[mesh.node_groups["bottom"]].mean(axis=0)
    clamped = mesh.node_groups["top"] if clamp else np.zeros(0, dtype=int)
    return Structure(mesh.nodes, blocks, clamped, mesh.node_groups["bottom"], ref, np.array(fixed)), blocks


def test_reduced_tangent_matches_central_differences(helix_mesh):
    _, mesh = helix_mesh
    S, blocks = _structure(mesh)
    rng = np.random.default_rng(0)
    mats = [_material(b, 80.0, np.array([-0.005, 0.02, 0.02])) for b in blocks]
    C, E = [m[0] for m in mats], [m[1] for m in mats]
    st = S.update(State(np.zeros_like(mesh.nodes)), 0.02 * rng.normal(size=S.n_dofs))
    st.psi[:2] = [0.2, -0.15]  # a finite end rotation
    S.apply_reference(st)
    f = np.array([0.0, 0.0, -0.1])
    K = S.matrix(S.assemble(st, C, E, f).tangent)
    assert abs(K - K.T).max() < 1e-9 * abs(K).max()
    for part in ("free", "translation", "rotation"):
        v = np.zeros(S.n_dofs)
        if part == "free":
            v[: S.rp] = rng.normal(size=S.rp)
        elif part == "translation":
            v[S.rp: S.rp + 3] = rng.normal(size=3)
        else:
            v[S.rp + 3: S.rp + 5] = rng.normal(size=2)
        h = 1e-6
        rp_ = S.assemble(S.update(st, v, h), C, E, f, False).residual
        rm_ = S.assemble(S.update(st, v, -h), C, E, f, False).residual
        fd = (rp_ - rm_) / (2 * h)
        assert np.linalg.norm(fd - K @ v) < 1e-6 * np.linalg.norm(fd), part


def test_rigid_end_with_finite_rotation_moves_body_rigidly(straight_mesh):
    _, mesh = straight_mesh
    S, blocks = _structure(mesh, clamp=False, fixed=(True,) * 6)
    mats = [_material(b, 23.0) for b in blocks]
    C, E = [m[0] for m in mats], [m[1] for m in mats]
    st = State(np.zeros_like(mesh.nodes), np.array([0.1, 0.2, -0.3]), np.array([0.4, -0.3, 0.6]))
    S.apply_reference(st)
    opts = Solver(max_iterations=30, **TIGHT_NEWTON)  # converged to the last digits
    new, status = newton(Equilibrium(S, C, E, np.zeros(3)), st, opts, LinearSolver("pardiso"), Timings())
    assert status.converged
    R = rotation_matrix(st.psi)
    exact = st.u_ref + (mesh.nodes - S.reference_point) @ R.T - (mesh.nodes - S.reference_point)
    assert np.abs(new.u - exact).max() < 1e-8
    assert np.abs(exact).max() > 0.3  # a large motion, not a trivial one


def test_transpose_positions_give_the_transposes_values():
    rng = np.random.default_rng(3)
    A = sp.random(30, 30, density=0.15, random_state=rng)
    A = sp.csr_matrix(A + A.T + sp.eye(30))  # a symmetric pattern
    A.data = rng.normal(size=A.nnz)  # with unsymmetric values
    A.sort_indices()
    t = transpose_positions(A.indices, A.indptr)
    T = sp.csr_matrix((A.data[t], A.indices, A.indptr), shape=A.shape)
    assert np.array_equal(T.toarray(), A.toarray().T)
    B = sp.csr_matrix(np.triu(np.ones((4, 4))))  # not structurally symmetric
    with pytest.raises(ValueError, match="not structurally symmetric"):
        transpose_positions(B.indices, B.indptr)
    C = sp.csr_matrix(np.array([[1.0, 1, 0], [1, 1, 1], [0, 0, 1]]))  # (1, 2) has no transpose
    with pytest.raises(ValueError, match="not structurally symmetric"):
        transpose_positions(C.indices, C.indptr)


def test_the_symmetric_part_of_calculix_law_tangent(helix_mesh):
    # CalculiX's thermal kinematics (gradient_split) give an unsymmetric tangent; the problem
    # offers its symmetric part's upper triangle for a symmetric factorisation, and the
    # symmetric law offers none (its tangent is factorised as it is)
    _, mesh = helix_mesh
    blocks = blocks_of(mesh)
    ref = mesh.nodes[mesh.node_groups["bottom"]].mean(axis=0)
    fixed = np.array([False] * 5 + [True])
    mats = [_material(b, 80.0, np.array([-0.005, 0.02, 0.02])) for b in blocks]
    C, E = [m[0] for m in mats], [m[1] for m in mats]
    f = np.array([0.0, 0.0, -0.1])
    split = Structure(mesh.nodes, blocks, mesh.node_groups["top"], mesh.node_groups["bottom"], ref,
                      fixed, gradient_split=True)
    st = split.update(State(np.zeros_like(mesh.nodes)), 0.02 * np.random.default_rng(0).normal(size=split.n_dofs))
    eq = Equilibrium(split, C, E, f)
    data = eq.evaluate(st, True).tangent
    K = split.matrix(data).toarray()
    assert np.abs(K - K.T).max() > 1e-6 * np.abs(K).max()
    upper = eq.symmetric_part(data)
    assert np.allclose(upper.toarray(), np.triu(0.5 * (K + K.T)), rtol=0, atol=1e-13 * np.abs(K).max())
    sym = Equilibrium(_structure(mesh)[0], C, E, f)
    assert sym.symmetric_part(sym.evaluate(st, True).tangent) is None
