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
        self._sol = None
        self._full = None
        if kind == "pardiso":
            try:
                from pypardiso import PyPardisoSolver

                self._pardiso = PyPardisoSolver(mtype=-2)
            except (ImportError, OSError):
                self.kind = "superlu"

    def factorize(self, upper: sp.csr_matrix, full: sp.csr_matrix) -> None:
        """Factorise K (upper: its upper triangle, for PARDISO; full: all of it, for the refinement
        and SuperLU). The factors are kept for solve() until the next factorize()."""
        t0 = time.perf_counter()
        if self.kind == "pardiso":
            ps = self._pardiso
            ps.set_phase(22 if self._analysed else 12)
            try:
                ps._call_pardiso(upper, np.zeros((upper.shape[0], 1)))
            except Exception as exc:  # PyPardisoError: structurally singular or out of memory
                raise LinearSolveError(f"PARDISO factorisation failed: {exc}") from None
            self._analysed = True
            ps.set_phase(33)
            self._sol = lambda rhs: ps._call_pardiso(upper, np.asfortranarray(rhs[:, None]))[:, 0]
        else:
            try:
                lu = spla.splu(full.tocsc())
            except RuntimeError as exc:
                raise LinearSolveError(f"SuperLU factorisation failed: {exc}") from None
            self._sol = lu.solve
        self._full = full
        self.factorizations += 1
        self.timings["factorize"] += time.perf_counter() - t0

    def solve(self, b: np.ndarray, refine: int = 2) -> np.ndarray:
        """x = K⁻¹ b with the last factorisation, refined against the full K."""
        t0 = time.perf_counter()
        x = self._sol(b)
        bn = max(np.linalg.norm(b), 1e-300)
        for _ in range(refine):
            res = b - self._full @ x
            # PARDISO's perturbed pivots or SuperLU's rounding: refine only when it matters
            if np.linalg.norm(res) <= 1e-10 * bn:
                break
            x = x + self._sol(res)
        if not np.all(np.isfinite(x)):
            raise LinearSolveError("linear solve produced non-finite values (singular tangent)")
        self.timings["solve"] += time.perf_counter() - t0
        return x

    def release(self) -> None:
        if self._pardiso is not None and self._analysed:
            self._pardiso.free_memory(everything=True)
            self._analysed = False
