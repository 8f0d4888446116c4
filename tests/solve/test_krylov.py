"""The preconditioned GMRES that lets Newton use a new tangent through an earlier tangent's
factors (solver.krylov_iterations): exact answers on small systems."""

import numpy as np
import scipy.sparse as sp

from tcpa.solve.newton import _gmres


def _system(n=40, seed=0):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.2, random_state=rng) + sp.eye(n) * n
    return A.tocsr(), rng.normal(size=n), rng


def test_with_the_exact_inverse_it_takes_one_iteration():
    A, b, _ = _system()
    Ainv = np.linalg.inv(A.toarray())
    x, k = _gmres(A, b, lambda v: Ainv @ v, 1e-12, 10)
    assert k == 1 and np.allclose(A @ x, b, rtol=0, atol=1e-10 * np.linalg.norm(b))


def test_a_rank_k_change_of_the_factorised_matrix_takes_at_most_k_plus_one():
    # the tangent changed by a rank-3 term since its factorisation (e.g. contact points switching
    # on): GMRES on (A + U Vᵀ) A⁻¹ finds the exact answer within 4 iterations
    A, b, rng = _system()
    Ainv = np.linalg.inv(A.toarray())
    U, V = rng.normal(size=(40, 3)), rng.normal(size=(40, 3))
    B = sp.csr_matrix(A.toarray() + U @ V.T)
    x, k = _gmres(B, b, lambda v: Ainv @ v, 1e-10, 10)
    assert x is not None and k <= 4
    assert np.linalg.norm(B @ x - b) <= 1e-9 * np.linalg.norm(b)
    # too few iterations allowed: no answer, so that Newton factorises instead
    x, k = _gmres(B, b, lambda v: Ainv @ v, 1e-10, 2)
    assert x is None and k == 2


def test_the_true_residual_meets_the_tolerance_it_reports():
    A, b, rng = _system(seed=3)
    M = np.linalg.inv(A.toarray() + 0.3 * np.diag(rng.normal(size=40)) * 40)
    for rtol in (1e-2, 1e-4, 1e-8):
        x, k = _gmres(A, b, lambda v: M @ v, rtol, 40)
        assert x is not None
        assert np.linalg.norm(b - A @ x) <= 1.0001 * rtol * np.linalg.norm(b)
