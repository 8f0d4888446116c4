"""The constrained system: reduced tangent vs finite differences (rigid end with finite
rotation included), and a rigid end given a finite rotation carrying the body rigidly."""

import numpy as np
import pytest

from tcpa.config import Config, Solver
from tcpa.fem.assembly import State, Structure, left_jacobian, rotation_matrix, rotation_vector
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
