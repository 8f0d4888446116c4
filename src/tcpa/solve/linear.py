"""Sparse direct solvers for the (symmetric, possibly indefinite) reduced tangent.

'pardiso': MKL PARDISO through pypardiso's ctypes binding, matrix type -2 (real symmetric
indefinite, Bunch–Kaufman pivoting), upper triangle only; the ordering and symbolic analysis
(phase 11) are done once per sparsity pattern and reused, each Newton iteration pays only the
numerical factorisation (phase 22) and the solve (33). 'superlu': SciPy's SuperLU on the full
matrix, the fallback. Both refine the solution iteratively against the full matrix.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["LinearSolver", "LinearSolveError"]


class LinearSolveError(RuntimeError):
    pass


class LinearSolver:
    def __init__(self, kind: str = "pardiso"):
        self.kind = kind
        self._pardiso = None
        self._analysed = False
        self.timings = {"factorize": 0.0, "solve": 0.0}
        self.factorizations = 0
        if kind == "pardiso":
            try:
                from pypardiso import PyPardisoSolver

                self._pardiso = PyPardisoSolver(mtype=-2)
            except (ImportError, OSError):
                self.kind = "superlu"

    def solve(self, upper: sp.csr_matrix, full: sp.csr_matrix, b: np.ndarray,
              refine: int = 2) -> np.ndarray:
        """Solve K x = b; upper is the upper triangle of K (PARDISO), full the whole K."""
        t0 = time.perf_counter()
        if self.kind == "pardiso":
            ps = self._pardiso
            ps.set_phase(22 if self._analysed else 12)
            try:
                ps._call_pardiso(upper, np.zeros((upper.shape[0], 1)))
            except Exception as exc:  # PyPardisoError: structurally singular or out of memory
                raise LinearSolveError(f"PARDISO factorisation failed: {exc}") from None
            self._analysed = True
            t1 = time.perf_counter()
            ps.set_phase(33)
            sol = lambda rhs: ps._call_pardiso(upper, np.asfortranarray(rhs[:, None]))[:, 0]  # noqa: E731
        else:
            try:
                lu = spla.splu(full.tocsc())
            except RuntimeError as exc:
                raise LinearSolveError(f"SuperLU factorisation failed: {exc}") from None
            t1 = time.perf_counter()
            sol = lu.solve
        self.factorizations += 1
        x = sol(b)
        for _ in range(refine):
            res = b - full @ x
            if np.linalg.norm(res) <= 1e-12 * max(np.linalg.norm(b), 1e-300):
                break
            x = x + sol(res)
        if not np.all(np.isfinite(x)):
            raise LinearSolveError("linear solve produced non-finite values (singular tangent)")
        t2 = time.perf_counter()
        self.timings["factorize"] += t1 - t0
        self.timings["solve"] += t2 - t1
        return x

    def release(self) -> None:
        if self._pardiso is not None and self._analysed:
            self._pardiso.free_memory(everything=True)
            self._analysed = False
