"""Sparse direct solvers for the reduced tangent: symmetric, possibly indefinite, or (CalculiX's
non-conservative thermal law, thermal_measure = 'gradient') unsymmetric.

'pardiso': MKL PARDISO through pypardiso's ctypes binding, matrix type -2 (real symmetric
indefinite, Bunch–Kaufman pivoting), upper triangle only, or 11 (real unsymmetric, the full
matrix) where an unsymmetric matrix is given (friction; for CalculiX's law Newton gives its
tangent's symmetric part, tcpa.solve.newton, and this one only where GMRES fails on those
factors); the ordering and symbolic analysis (phase 11) are done once per sparsity pattern and
reused, each Newton iteration pays only the numerical
factorisation (phase 22) and the solve (33). The ordering is approximate minimum degree or
METIS's nested dissection, whichever PARDISO's analysis counts the fewer flops for (measured
2026-12-20, one core: the default coil's 19 083 DOF, minimum degree, 6.13 GFlop against 6.68 and
0.26 s a factorisation against 0.30 s; once its turns touch, nested dissection, 10.6 against
13.7; a 20-annulus section's 75 603 DOF, nested dissection, 116 against 480), each analysed
once in a handle of its own; or the one the caller gives (a pattern coupled by contact: nested
dissection, tcpa.fem.model.Equilibrium.ordering). Cholesky (matrix
type 2) was measured too and not taken: 6 % faster on the default coil's pattern, no faster on
its contact pattern, and a tangent heated from the unloaded shape is indefinite anyway.
'mumps': MUMPS (python-mumps, sequential), symmetric LDLᵀ with pivoting on the upper triangle,
the analysis reused likewise.
'superlu': SciPy's SuperLU on the full matrix, the fallback (also when the library of 'pardiso'
or 'mumps' is missing). All refine the solution iteratively against the full matrix, PARDISO only
after a factorisation with perturbed pivots (without them its pivoted solve is backward stable:
on the default run the first solve's relative residual is at most 9e-9, median 2e-11, and
refining 32 of 192 solves changed no Newton iteration count; skipping the check saves 3 of its 7 s
of solves).
"""

from __future__ import annotations

import os
import time
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit, prange

__all__ = ["LinearSolver", "LinearSolveError", "matvec"]


def matvec(A, x: np.ndarray) -> np.ndarray:
    """A @ x. For a CSR matrix of doubles and a vector, a compiled product parallel over the rows
    that sums each row in SciPy's order, so the bits are the same (the CalculiX bench's
    38 523-DOF tangent: 4.8 ms against 8.5 ms at two threads, measured 2026-12-21)."""
    if getattr(A, "format", None) == "csr" and A.data.dtype == np.float64 and x.ndim == 1 \
            and x.dtype == np.float64 and A.shape[1] == len(x):
        return _csr_matvec(A.indptr, A.indices, A.data, x)
    return A @ x


@njit(parallel=True, cache=True)
def _csr_matvec(indptr, indices, data, x):
    y = np.empty(len(indptr) - 1)
    for i in prange(len(indptr) - 1):
        acc = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            acc += data[k] * x[indices[k]]
        y[i] = acc
    return y


class LinearSolveError(RuntimeError):
    pass


@lru_cache(maxsize=1)
def _mkl_rt() -> str | None:
    """Path of MKL's runtime library from the installed `mkl` wheel's file list, or None.
    pypardiso otherwise looks for it by a recursive glob under sys.prefix (0.6 s per solver, and
    once more for the solver its package import makes)."""
    import importlib.metadata as md

    try:
        files = md.files("mkl") or []
    except md.PackageNotFoundError:
        return None
    paths = sorted((str(f.locate()) for f in files if f.name.startswith("libmkl_rt")), key=len)
    return next((p for p in paths if os.path.exists(p)), None)


class LinearSolver:
    def __init__(self, kind: str = "pardiso", precision: str = "double"):
        """kind: 'pardiso', 'mumps' or 'superlu'; precision: 'double', or 'single' for PARDISO's
        factors and solves of a symmetric tangent in single precision, or 'auto' for whichever
        factorize() is told for each new pattern (double where it is told nothing). Unsymmetric
        tangents, and the other solvers, factorise in double either way."""
        if precision not in ("double", "single", "auto"):
            raise ValueError(f"precision = {precision!r}: must be 'double', 'single' or 'auto'")
        self.kind = kind
        self.precision = precision
        self._single = False  #: whether the present pattern's factors are single precision
        self.single_factorizations = 0  #: of self.factorizations, those in single precision
        self._pardiso = None
        self._analysed = False
        self.timings = {"factorize": 0.0, "solve": 0.0}
        self.factorizations = 0
        self.analyses = 0  #: PARDISO orderings and symbolic analyses
        self._sol = None
        self._data = None
        self._full = None
        self._pattern = None
        self._ia = self._ja = None
        self._mumps = None
        if kind == "mumps":
            try:
                import mumps

                self._mumps = mumps.Context()
            except ImportError:
                self.kind = "superlu"
        if kind == "pardiso":
            try:
                # before the import: pypardiso's package import makes a solver of its own, which
                # without this variable globs sys.prefix for the library (0.6 s)
                mkl_rt = _mkl_rt()
                if "PYPARDISO_MKL_RT" not in os.environ and mkl_rt is not None:
                    os.environ["PYPARDISO_MKL_RT"] = mkl_rt
                # MKL's OpenMP threads spin 200 ms after each call (KMP_BLOCKTIME) on the cores
                # that numba's own threads need for the residual and tangent next: on 2 cores
                # the CalculiX bench's tcpa side took 26.2–26.8 s with 0 against 28.7–29.1 s
                # (measured 2026-12-25, the same bits). Read when MKL's OpenMP starts.
                os.environ.setdefault("KMP_BLOCKTIME", "0")
                from pypardiso import PyPardisoSolver

                self._pardiso = PyPardisoSolver(mtype=-2)
            except (ImportError, OSError):
                self.kind = "superlu"

    def factorize(self, upper: sp.csr_matrix | None, full: sp.csr_matrix,
                  ordering: int | None = None, precision: str | None = None) -> None:
        """Factorise K (upper: its upper triangle, for PARDISO and MUMPS, or None where K is not
        symmetric; full: all of it, for the refinement and SuperLU). The factors are kept for
        solve() until the next factorize(). ordering: PARDISO's ordering for a new pattern's
        analysis (see _analyse; None: the cheaper of the two). precision: 'single' or 'double',
        that of a new pattern's factors where this solver's precision is 'auto' (None: double);
        like the ordering it is decided once per pattern."""
        t0 = time.perf_counter()
        symmetric = upper is not None
        given = upper if symmetric else full
        if self.kind == "pardiso":
            new = self._pattern is not given.indptr
            if new:  # a new pattern: 1-based index arrays, once
                self.release()  # the old pattern's factors and analysis
                self._single = symmetric and (self.precision == "single" or (
                    self.precision == "auto" and precision == "single"))
                self._pattern = given.indptr
                self._ia = (given.indptr + 1).astype(np.int32)
                self._ja = (given.indices + 1).astype(np.int32)
            data = given.data.astype(np.float32) if self._single else given.data
            if new:
                # -2: real symmetric indefinite (Bunch–Kaufman); 11: real unsymmetric
                self._analyse(-2 if symmetric else 11, data, ordering)
            err = self._call(22, data, np.zeros(given.shape[0]))[1]
            if err:
                raise LinearSolveError(f"PARDISO factorisation failed (error {err})")
            self.single_factorizations += self._single
            self._data = data
            self._sol = None  # solve() calls _pardiso_solve (a bound method here would be a cycle)
        elif self.kind == "mumps":
            if self._pattern is not given.indptr:
                self._pattern = given.indptr
                self._analysed = False
            ctx = self._mumps
            ctx.set_matrix(given, symmetric=symmetric)
            try:
                ctx.factor(reuse_analysis=self._analysed)
            except Exception as exc:  # mumps.MUMPSError: singular or out of memory
                raise LinearSolveError(f"MUMPS factorisation failed: {exc}") from None
            self._analysed = True
            self._sol = ctx.solve
        else:
            try:
                lu = spla.splu(full.tocsc())
            except RuntimeError as exc:
                raise LinearSolveError(f"SuperLU factorisation failed: {exc}") from None
            self._sol = lu.solve
        self._full = full
        self.factorizations += 1
        self.timings["factorize"] += time.perf_counter() - t0

    def _analyse(self, mtype: int, data: np.ndarray, ordering: int | None = None) -> None:
        """PARDISO's ordering and symbolic analysis (phase 11) of the stored pattern as matrix
        type mtype, with the given ordering (iparm(2): 0 approximate minimum degree, 2 METIS's
        nested dissection) or else with whichever of the two the analysis counts the fewer
        factorisation flops for (ties: minimum degree). The two are analysed in two PARDISO
        handles and the loser's released, so that neither is analysed twice."""
        ps = self._pardiso
        ps.mtype = mtype
        if ordering is not None:
            self._analyse_once(mtype, data, ordering)
        else:
            flops_md = self._analyse_once(mtype, data, 0)
            md = (ps.pt.copy(), ps.iparm.copy())  # minimum degree's handle and its counts
            ps.pt[:] = 0  # a second, empty handle
            flops_nd = self._analyse_once(mtype, data, 2)
            nd = (ps.pt.copy(), ps.iparm.copy())
            keep, lose = (md, nd) if flops_nd >= flops_md else (nd, md)
            ps.pt[:] = lose[0]
            self._call(-1, data, np.zeros(len(self._ia) - 1))  # frees the loser's handle
            ps.pt[:], ps.iparm[:] = keep
        # MKL's default iparm(8) = 2 refines every solve twice (three triangular solves),
        # perturbed pivots or not; 0 refines only after perturbed pivots. After those, solve()
        # refines against the full matrix itself when the residual asks for it.
        ps.iparm[7] = 0
        self._analysed = True

    def _analyse_once(self, mtype: int, data: np.ndarray, ordering: int) -> float:
        """One analysis (phase 11) with MKL's defaults for mtype and the given ordering; returns
        the flops it counts for a factorisation."""
        ps = self._pardiso
        self._defaults(mtype)
        ps.iparm[1] = ordering
        if ordering != 0 and not self.single:
            # Nested dissection's classic factorisation in double on more than one thread sums
            # in an order that varies from call to call (a refactorised tangent's solutions
            # 5e-15 apart between two solvers, symmetric or unsymmetric; a 20-annulus coil's
            # run ended 4e-15 apart from itself), so a run would not repeat itself. MKL's
            # improved two-level factorisation (iparm(24) = 10) gave the same bits every time,
            # at the classic one's speed (measured 2026-12-21). It is used at one thread too,
            # so that a study's one-thread workers and a two-thread run on a small pattern
            # (where neither parallelises) still agree to the bit, as the cluster tests ask.
            # Minimum degree takes no two-level factorisation, and repeats itself already.
            ps.iparm[23] = 10
        err = self._call(11, data, np.zeros(len(self._ia) - 1))[1]
        if err:
            raise LinearSolveError(f"PARDISO analysis failed (error {err})")
        self.analyses += 1
        return float(ps.iparm[18])

    def _defaults(self, mtype: int) -> None:
        """MKL's default iparm for mtype (pardisoinit), set explicitly (iparm(1) = 1) so that the
        ordering can be chosen."""
        import ctypes

        ps = self._pardiso
        init = ps.libmkl.pardisoinit
        init.restype = None
        iparm = np.zeros(64, dtype=np.int32)
        dummy = np.zeros(64, dtype=ps._pt_type[1])  # pardisoinit also clears pt: not ours
        init(dummy.ctypes.data_as(ctypes.POINTER(ps._pt_type[0])), ctypes.byref(ctypes.c_int32(mtype)),
             iparm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)))
        ps.iparm[:] = iparm
        ps.iparm[0] = 1
        if self.single and mtype == -2:
            # Single factors round at 6e-8, and on a soft coil that shows in the solution at
            # 1e-4: what would be rounding in double becomes a difference a resumed run must not
            # have. So one thread's triangular solves, whose sums come in the same order every
            # call (the parallel ones differed by up to 7e-6 between calls; at one thread the
            # factorisation is as fast). An unsymmetric tangent stays in double: its analysis
            # scales and matches by the values it is given (the state where the pattern last
            # grew, which a resumed run does not have), and without them the single factors of
            # the heated default coil's tangent, factorised as unsymmetric, took GMRES 25
            # iterations to a residual of 1e-3 instead of 1 (measured 2026-12-20).
            ps.iparm[27] = 1
            ps.iparm[24] = 1
        # MKL counts the factors' nonzeros and flops only where these are -1 on entry
        ps.iparm[17] = ps.iparm[18] = -1

    def _call(self, phase: int, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, int]:
        """One call of MKL's pardiso() on the stored pattern (the binding's library handle and
        solver memory; index arrays converted once per pattern rather than per call)."""
        import ctypes

        ps = self._pardiso
        real = self._dtype
        if a.dtype != real:  # a call with another precision's data would read it as garbage
            raise ValueError(f"PARDISO set up for {np.dtype(real)}, given {a.dtype} matrix data")
        b = np.ascontiguousarray(b, dtype=real)
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        fp = ctypes.POINTER(ctypes.c_float if real is np.float32 else ctypes.c_double)
        ps._mkl_pardiso(ps.pt.ctypes.data_as(ctypes.POINTER(ps._pt_type[0])),
                        ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
                        ctypes.byref(ctypes.c_int32(ps.mtype)), ctypes.byref(ctypes.c_int32(phase)),
                        ctypes.byref(ctypes.c_int32(len(self._ia) - 1)), a.ctypes.data_as(fp),
                        self._ia.ctypes.data_as(i32), self._ja.ctypes.data_as(i32),
                        ps.perm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(1)),
                        ps.iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(0)),
                        b.ctypes.data_as(fp), x.ctypes.data_as(fp), ctypes.byref(err))
        return x.astype(np.float64, copy=False), err.value

    @property
    def single(self) -> bool:
        """Whether PARDISO factorises the present pattern in single precision."""
        return self._single and self.kind == "pardiso"

    @property
    def _dtype(self):
        """The precision PARDISO is set up for on the present pattern (iparm(28))."""
        return np.float32 if self._pardiso.iparm[27] == 1 else np.float64

    def _pardiso_solve(self, rhs: np.ndarray) -> np.ndarray:
        x, err = self._call(33, self._data, rhs)
        if err:
            raise LinearSolveError(f"PARDISO solve failed (error {err})")
        return x

    @property
    def negative_eigenvalues(self) -> int | None:
        """Negative eigenvalues of the matrix last factorised where it is symmetric (the inertia
        of PARDISO's LDLᵀ factors, Sylvester's law: iparm(23)); None where the solver does not
        tell (an unsymmetric matrix, MUMPS, SuperLU)."""
        if self.kind != "pardiso" or self._data is None or self._pardiso.mtype != -2:
            return None
        return int(self._pardiso.iparm[22])

    @property
    def factor_gflop(self) -> float | None:
        """GFlop of a factorisation on the present pattern, as PARDISO's analysis counts them
        (None for the other solvers)."""
        if self.kind != "pardiso" or not self._analysed:
            return None
        return float(self._pardiso.iparm[18]) / 1e3

    def precondition(self, b: np.ndarray) -> np.ndarray:
        """One solve with the held factors, unrefined (a preconditioner's application; its time
        is the caller's to count)."""
        return self._pardiso_solve(b) if self.kind == "pardiso" else self._sol(b)

    def solve(self, b: np.ndarray, refine: int = 2) -> np.ndarray:
        """x = K⁻¹ b with the last factorisation, refined against the full K."""
        t0 = time.perf_counter()
        once = self._pardiso_solve if self.kind == "pardiso" else self._sol
        x = once(b)
        bn = max(np.linalg.norm(b), 1e-300)
        if self.kind == "pardiso" and self._pardiso.iparm[13] == 0:
            refine = 0  # no perturbed pivots: the pivoted LDLᵀ / LU solve is backward stable
        for _ in range(refine):
            res = b - matvec(self._full, x)
            # PARDISO's perturbed pivots or SuperLU's rounding: refine only when it matters
            if np.linalg.norm(res) <= 1e-10 * bn:
                break
            x = x + once(res)
        if not np.all(np.isfinite(x)):
            raise LinearSolveError("linear solve produced non-finite values (singular tangent)")
        self.timings["solve"] += time.perf_counter() - t0
        return x

    def release(self) -> None:
        """Free the factors and analysis held by PARDISO / MUMPS (the solver stays usable: the
        next factorize() analyses again). Called at the end of every run: PARDISO's memory is
        outside Python's and is not freed with the object, so a process that runs many models
        (a study's Dask worker) would otherwise keep every run's factors."""
        if self._pardiso is not None and self._analysed:
            self._call(-1, np.zeros(len(self._ja), self._dtype), np.zeros(len(self._ia) - 1))
        if self._mumps is not None and self._analysed:
            self._mumps = type(self._mumps)()  # a fresh context; the old one frees its memory
        self._analysed = False
        self._sol = self._data = None
        self._pattern = None

    def __del__(self):
        try:
            self.release()
        except Exception:  # interpreter shutdown: the library may be gone already
            pass
