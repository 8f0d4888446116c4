"""Newton–Raphson with a backtracking line search, for one load / temperature increment."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import Solver
from ..fem.assembly import csr_view
from .linear import LinearSolveError, LinearSolver, matvec
from .problem import Problem

__all__ = ["NewtonStatus", "newton", "Timings"]


@dataclass
class Timings:
    assembly: float = 0.0
    factorize: float = 0.0
    solve: float = 0.0
    iterations: int = 0
    factorizations: int = 0
    krylov_iterations: int = 0  #: GMRES iterations (those that ended in a factorisation included)
    shifts: int = 0  #: factorisations of a shifted tangent (K + σ diag|K|: _shift_indefinite)


@dataclass
class NewtonStatus:
    converged: bool
    iterations: int
    residuals: list[float] = field(default_factory=list)  #: N, reduced residual norm per iteration
    factorizations: int = 0
    message: str = ""
    evaluation: Any = None  #: the problem's evaluation at the returned state, when converged
    stagnated: bool = False  #: converged by accepting a stalled residual (see accept_stagnation)
    accepted_residual: float | None = None  #: N, the residual of the iterate accepted so
    krylov_iterations: int = 0  #: preconditioned GMRES iterations (one linear solve each)
    shifts: int = 0  #: factorisations of a shifted tangent (counted in factorizations too)


def newton(problem: Problem, state, opts: Solver, solver: LinearSolver,
           timings: Timings, accept_stagnation: bool = False) -> tuple[Any, NewtonStatus]:
    """Solve problem.evaluate(x).residual = 0 starting from state. Returns the new state (the
    input state if not converged) and the status, whose `evaluation` is that of the returned
    state when converged.

    Converged when ‖r‖ <= max(rtol ‖r₀‖, atol) and the last correction's largest component is
    <= utol (mm; rad for the reference rotation). At opts.max_iterations, an iteration whose
    residual has fallen steadily (each of the last 5 iterations, by half over them) goes on, up
    to twice as many; so does one whose last residual is its lowest and at most half the lowest
    before those 5 (_progressing). With opts.refactor_ratio > 0 the factorised
    tangent is kept while every iteration reduces the residual by at least that ratio
    (modified Newton); otherwise (and whenever the ratio is missed) the consistent tangent is
    assembled and factorised anew, and so it is while the problem's constraints are active
    (a gap below problem.active_gap) unless the same ones are active (evaluation.active) as
    where the kept tangent was formed. Where a new tangent is needed after the increment's first
    factorisation, and that factorisation cost at least opts.krylov_min_gflop, the new tangent is
    first solved with by GMRES (up to opts.krylov_iterations, preconditioned by the factors held)
    and factorised only where GMRES does not reach KRYLOV_RTOL; the iterations that keep it
    solve with it by GMRES too (so that the ratio and active-set rules judge the tangent in use).
    Where the tangent is unsymmetric but the problem offers its symmetric part
    (problem.symmetric_part: CalculiX's thermal law, whose skew part is small) and
    opts.krylov_iterations > 0, that part is factorised in its place (a symmetric factorisation,
    0.6× the unsymmetric one's time) and the step solved with the tangent itself by GMRES on its
    factors; so is every later iteration's step, each with its own tangent (the factors are never
    used alone, and may be single precision: problem.factor_precision). Where GMRES fails on the
    factors of the same tangent's symmetric part, the rest of the call factorises the tangent
    itself; where it fails on older factors (a new tangent tried on the factors held), that
    tangent's own symmetric part is factorised and tried first. While the factors held are of a
    symmetric part and no contact face is near, a new tangent that goes to GMRES is not assembled:
    GMRES takes its products as differences of the residual (ResidualDifferences), and it is
    assembled only where it is to be factorised after all.
    Where a factorised symmetric tangent has negative eigenvalues (a conservative problem,
    opts.indefinite_shift > 0), one step is taken with factors of K + σ diag|K| instead and the
    next iterate's tangent is factorised (_shift_indefinite).
    """
    t0 = time.perf_counter()
    ev = problem.evaluate(state, True)
    r, data, energy = ev.residual, ev.tangent, ev.energy
    tangent_active = ev.active  #: the active constraints where the factorised tangent was formed
    timings.assembly += time.perf_counter() - t0
    rn = float(np.linalg.norm(r))
    gap = ev.gap
    status = NewtonStatus(False, 0, [rn])
    tol = max(opts.rtol * rn, opts.atol)
    if rn <= opts.atol:
        status.converged = True
        status.evaluation = ev
        return state, status
    current = state
    best = None  #: (residual norm, state, evaluation) of the best iterate so far
    limit = opts.max_iterations
    it = 0
    krylov = False  #: whether a new tangent is tried by GMRES on this call's factors first
    in_use = None  #: (upper or None, full) matrices of the tangent in use
    tangent_data = None  #: its values
    approx = False  #: whether the factors held are of its symmetric part (problem.symmetric_part)
    exact = False  #: whether GMRES failed on such factors: factorise unsymmetric tangents themselves
    by_gmres = False  #: whether it is applied by GMRES (else: it is the factorised one)
    shifted = False  #: whether the factors held are of a shifted tangent (_shift_indefinite)
    while it < limit:
        it += 1
        status.iterations = it
        timings.iterations += 1
        f0, s0 = solver.timings["factorize"], solver.timings["solve"]
        try:
            factorise = False
            if isinstance(data, ResidualDifferences):  # a new tangent known by its products
                in_use, by_gmres, tangent_data = (None, data), True, None
            elif data is not None:  # a new tangent: GMRES on this call's factors, or factorised
                # (always after a shifted step: its factors are checked for negative eigenvalues)
                in_use, by_gmres, tangent_data = problem.matrices(data), krylov and not shifted, data
                factorise = not by_gmres
            du = None
            if by_gmres:
                du = _krylov_step(in_use[1], r, solver, opts, status, timings)
                if du is None and isinstance(in_use[1], ResidualDifferences):
                    # to be factorised: assembled at the state it stands for after all
                    ta = time.perf_counter()
                    ev_c = problem.evaluate(in_use[1].state, True)
                    timings.assembly += time.perf_counter() - ta
                    tangent_data = ev_c.tangent
                    in_use = problem.matrices(tangent_data)
                    tangent_active = ev_c.active
                if du is None:  # GMRES did not converge: factorise the tangent in use after all
                    # (where those were the factors of an older tangent's symmetric part, the
                    # new tangent's own symmetric part is factorised next, not the tangent itself:
                    # only GMRES failing on the factors of the same tangent's part sets exact)
                    by_gmres, factorise = False, True
            if factorise:
                # an unsymmetric tangent whose symmetric part is close to it: factorise that part
                # (symmetric, cheaper) and solve with the tangent itself by GMRES on its factors
                part = None if exact or in_use[0] is not None or opts.krylov_iterations == 0 else \
                    getattr(problem, "symmetric_part", lambda d: None)(tangent_data)
                approx = part is not None
                solver.factorize(*((part, in_use[1]) if approx else in_use), **_pattern_hints(problem))
                status.factorizations += 1
                timings.factorizations += 1
                shifted = (not approx and in_use[0] is not None and problem.conservative
                           and _shift_indefinite(solver, in_use, opts.indefinite_shift, status, timings))
                krylov = (opts.krylov_iterations > 0
                          and (solver.factor_gflop or 0.0) >= opts.krylov_min_gflop)
                if approx:
                    du = _krylov_step(in_use[1], r, solver, opts, status, timings)
                    if du is None:  # those factors do not do here: the tangent's own for this call
                        exact, approx = True, False
                        solver.factorize(*in_use, **_pattern_hints(problem))
                        status.factorizations += 1
                        timings.factorizations += 1
            if du is None:
                du = solver.solve(-r)
        except LinearSolveError as exc:
            status.message = str(exc)
            return state, status
        timings.factorize += solver.timings["factorize"] - f0
        timings.solve += solver.timings["solve"] - s0
        step = 1.0
        t0 = time.perf_counter()
        trial = problem.update(current, du, step)
        ev_t = problem.evaluate(trial, False)
        step, trial, ev_t = _limit_penetration(problem, current, du, gap, step, trial, ev_t)
        r_t, energy_t = ev_t.residual, ev_t.energy
        rn_t = float(np.linalg.norm(r_t))
        if opts.line_search:
            # A conservative problem: a step is accepted when it lowers the residual norm or gives
            # sufficient decrease of the potential energy (Armijo); only if both fail is it
            # halved. A pure residual-norm merit would choke the first iterations of a soft coil.
            # Without a potential (friction) the residual norm alone judges.
            slope = float(r @ du) if problem.conservative else 0.0
            tries = 0
            while tries < 6 and not (
                    np.isfinite(rn_t) and (rn_t <= (1.0 - 1e-4 * step) * rn
                                           or (slope < 0 and energy_t <= energy + 1e-4 * step * slope))):
                step *= 0.5
                tries += 1
                trial = problem.update(current, du, step)
                ev_t = problem.evaluate(trial, False)
                r_t, energy_t = ev_t.residual, ev_t.energy
                rn_t = float(np.linalg.norm(r_t))
        status.residuals.append(rn_t)
        if np.isfinite(rn_t) and (best is None or rn_t < best[0]):
            best = (rn_t, trial, ev_t)
        if _cycling(status.residuals):
            timings.assembly += time.perf_counter() - t0
            status.message = (f"cycling: the residual alternates between {status.residuals[-2]:.3g} and "
                              f"{rn_t:.3g} N (a non-smooth residual, e.g. contact switching faces)")
            return _stalled(state, status, best, opts, accept_stagnation)
        if not np.isfinite(rn_t) or rn_t > 1e8 * max(rn, 1.0):
            timings.assembly += time.perf_counter() - t0
            status.message = f"diverged: residual {rn_t:.3g} N at iteration {it}"
            return state, status
        # converged: residual and correction both small, or the residual a thousand times
        # below its tolerance (then the next correction would be negligible)
        converged = rn_t <= 1e-3 * tol or (rn_t <= tol and step * float(np.abs(du).max()) <= opts.utol)
        # modified Newton: while contact carries force only as long as the same constraints do
        # as where the tangent was formed (an old tangent misses the points that have come into
        # contact since, and the iterations then wander)
        keep = (opts.refactor_ratio > 0 and rn_t <= opts.refactor_ratio * rn and step == 1.0
                and not shifted
                # factors of the symmetric part alone solve with the skew part left out (the
                # residual fell by 0.9 in such steps on the CalculiX bench): each iteration's own
                # tangent is solved with by GMRES on them instead
                and not (approx and not by_gmres)
                and (not ev_t.gap < problem.active_gap or _same(ev_t.active, tangent_active)))
        data = None
        if not converged and not keep:
            if approx and krylov and not np.isfinite(ev_t.gap):
                # the new tangent goes to GMRES on a symmetric part's factors: its products as
                # differences of the residual, where no contact face is near (a smooth
                # residual), instead of an assembly of the tangent (9x a residual's time on the
                # CalculiX bench's mesh). Only there: a difference divides the residual's
                # rounding by h ~ 1e-8, so the last bits in which PARDISO's factors differ
                # between thread counts would reach a run's printed digits; with a symmetric
                # tangent a study's one-thread workers equal a two-thread run to those digits.
                data = ResidualDifferences(problem, trial, r_t)
            else:
                ev_t = problem.evaluate(trial, True)
                r_t, data, energy_t = ev_t.residual, ev_t.tangent, ev_t.energy
            tangent_active = ev_t.active
        timings.assembly += time.perf_counter() - t0
        current, r, rn, energy = trial, r_t, rn_t, energy_t
        gap = ev_t.gap  # of the accepted trial
        if converged:
            status.converged = True
            status.evaluation = ev_t
            return current, status
        if it == limit == opts.max_iterations and _progressing(status.residuals):
            limit = 2 * opts.max_iterations  # still converging: finish it rather than cut back
    status.message = (f"not converged in {it} iterations "
                      f"(residual {rn:.3g} N, tolerance {tol:.3g} N)")
    return _stalled(state, status, best, opts, accept_stagnation)


def _pattern_hints(problem: Problem) -> dict:
    """What the problem asks of the solver for a new sparsity pattern's analysis: its ordering
    and its factors' precision (None where it does not say); read at each factorisation, since
    the pattern can grow within a Newton call."""
    return {"ordering": getattr(problem, "ordering", None),
            "precision": getattr(problem, "factor_precision", None)}


def _shift_indefinite(solver: LinearSolver, matrices, sigma: float, status: NewtonStatus,
                      timings: Timings) -> bool:
    """Where the symmetric tangent just factorised has negative eigenvalues (sigma > 0), factorise
    K + σ D instead, D the diagonal of |K|, with σ = sigma and then tenfold up to 1 until it has
    none. The step is then one of descent on the energy and short along the modes that made K
    indefinite (an increment's start on a closing coil, whose thermal strain has jumped before the
    turns have moved: the Newton step of the indefinite tangent swings the stack sideways by
    millimetres into the turns beside it); where K is positive definite nothing changes, so the
    iterations near the solution are Newton's. Returns whether it shifted: the step taken with
    such factors is then the only one (the next iteration factorises its own tangent)."""
    if sigma <= 0.0 or not (solver.negative_eigenvalues or 0) > 0:
        return False
    diagonals = [_diagonal_positions(m) for m in matrices]
    while (solver.negative_eigenvalues or 0) > 0 and sigma <= 1.0:
        solver.factorize(*(_shifted(m, at, sigma) for m, at in zip(matrices, diagonals)))
        status.factorizations += 1
        status.shifts += 1
        timings.factorizations += 1
        timings.shifts += 1
        sigma *= 10.0
    return True


def _diagonal_positions(m) -> np.ndarray:
    """Where a square CSR matrix's pattern holds its diagonal, row by row."""
    rows = np.repeat(np.arange(m.shape[0]), np.diff(m.indptr))
    at = np.flatnonzero(m.indices == rows)
    if len(at) != m.shape[0]:
        raise ValueError("the tangent's pattern lacks diagonal entries")
    return at


def _shifted(m, at: np.ndarray, sigma: float):
    """m + σ diag|m| (at: its diagonal's positions) on m's own pattern arrays, so that PARDISO
    keeps its analysis of that pattern."""
    data = m.data.copy()
    data[at] += sigma * np.abs(m.data[at])
    return csr_view(m.shape[0], data, m.indices, m.indptr)


class ResidualDifferences:
    """The tangent at a state known by its products only: K v ≈ (r(x + h v) − r(x)) / h, forward
    differences of the residual along v (x + h v: problem.update's step), h v at most
    √ε_mach (1 + the state's largest displacement, mm) in any unknown. Relative error about 1e-8,
    far below GMRES's tolerance; one residual evaluation per product, where assembling the
    tangent costs several (newton uses it with a symmetric part's factors, no contact face near)."""

    def __init__(self, problem: Problem, state, residual: np.ndarray):
        self.problem, self.state, self.residual = problem, state, residual
        u = getattr(state, "u", None)
        self._scale = 1.0 + (float(np.abs(u).max()) if u is not None and np.size(u) else 0.0)

    def apply(self, v: np.ndarray) -> np.ndarray:
        vn = float(np.abs(v).max())
        if vn == 0.0:
            return np.zeros_like(v)
        h = _SQRT_EPS * self._scale / vn
        ev = self.problem.evaluate(self.problem.update(self.state, v, h), False)
        return (ev.residual - self.residual) / h

    __matmul__ = apply  #: so that matvec (GMRES's product) takes it as it takes a matrix


_SQRT_EPS = float(np.sqrt(np.finfo(float).eps))


def _krylov_step(A, r: np.ndarray, solver: LinearSolver, opts: Solver, status: NewtonStatus,
                 timings: Timings):
    """The step A du = -r by GMRES preconditioned by the factors held (to KRYLOV_RTOL, at most
    opts.krylov_iterations), its time counted as the solver's; None where it does not converge."""
    tg = time.perf_counter()
    du, k = _gmres(A, -r, solver.precondition, KRYLOV_RTOL, opts.krylov_iterations)
    solver.timings["solve"] += time.perf_counter() - tg
    status.krylov_iterations += k
    timings.krylov_iterations += k
    return du


def _stalled(state, status: NewtonStatus, best, opts: Solver, accept: bool):
    """Newton stalled (the iteration limit or a cycle): with accept, the best iterate is taken
    as converged when its residual is below opts.stagnation_rtol × the problem's force level
    (a residual the non-smoothness of contact will not let fall further, negligible against the
    forces in the body); else the increment fails and the input state comes back."""
    if accept and best is not None and opts.stagnation_rtol > 0:
        rn, trial, ev = best
        level = float(getattr(ev, "force_scale", 0.0))
        if rn <= opts.stagnation_rtol * level:
            status.converged, status.stagnated, status.evaluation = True, True, ev
            status.accepted_residual = rn
            status.message = (f"accepted a stalled residual {rn:.3g} N <= {opts.stagnation_rtol:g} × "
                              f"the force level {level:.3g} N ({status.message})")
            return trial, status
    return state, status


def _progressing(residuals: list[float], span: int = 5) -> bool:
    """Whether Newton is converging, slowly or unevenly, rather than stuck: the residual fell at
    each of the last `span` iterations and by half over them (a closing coil's contact points
    settling one after another), or the last residual is the attempt's lowest and at most half
    the lowest before the last `span` iterations (contact points switching on and off on the way
    down). A cut-back would restart such an attempt from the increment's beginning."""
    r = residuals[-span - 1:]
    steady = len(r) == span + 1 and all(b < a for a, b in zip(r, r[1:])) and r[-1] <= 0.5 * r[0]
    earlier = residuals[:-span]
    uneven = len(earlier) > 0 and residuals[-1] < min(residuals[:-1]) and \
        residuals[-1] <= 0.5 * min(earlier)
    return steady or uneven


def _cycling(residuals: list[float], rel: float = 1e-3) -> bool:
    """Whether the last iterations repeat with period two (r_k ≈ r_(k-2) over three pairs, r_k ≠
    r_(k-1)): Newton is then jumping between two states and more iterations will not converge,
    so the increment is cut back at once rather than after all max_iterations."""
    r = residuals
    if len(r) < 6:
        return False
    same = all(abs(r[-i] - r[-i - 2]) <= rel * r[-i] for i in (1, 2, 3))
    return same and abs(r[-1] - r[-2]) > 10 * rel * r[-1]


def _limit_penetration(problem: Problem, current, du, gap, step, trial, ev_t):
    """Shorten a Newton step that would push the contact surfaces deep into each other.

    A tangent knows only the contact points active where it was formed: on a closing coil the
    full step drives the turns that are about to touch far through each other (tenths of a
    millimetre), and the iterations then spend themselves pushing them back out. The step is
    scaled (linearly in the smallest gap, a few times) so that the new deepest penetration is
    at most max(max_penetration, 1.5 × the current one); the line search then works from there.
    """
    limit = problem.max_penetration
    if not np.isfinite(limit):
        return step, trial, ev_t
    depth = max(limit, -1.5 * gap) if np.isfinite(gap) else limit
    g0 = gap if np.isfinite(gap) else 0.0
    for _ in range(4):
        g_t = ev_t.gap
        if not g_t < -depth:
            break
        step *= min(0.9, max(0.05, (g0 + depth) / (g0 - g_t)))
        trial = problem.update(current, du, step)
        ev_t = problem.evaluate(trial, False)
    return step, trial, ev_t


def _same(active, tangent_active) -> bool:
    """Whether two evaluations' active constraints are known and the same."""
    return active is not None and tangent_active is not None and np.array_equal(active, tangent_active)


#: GMRES's tolerance (its residual against the right-hand side's norm) where it stands in for a
#: factorisation: the step is then the exact Newton step's to about that fraction
KRYLOV_RTOL = 1e-3


def _gmres(A, b: np.ndarray, precondition, rtol: float, max_iterations: int):
    """(x, k): x with ‖b - A x‖ <= rtol ‖b‖ by right-preconditioned GMRES (x = M y, M one solve
    with factors of an earlier matrix), k its iterations; (None, k) where max_iterations do not
    reach rtol. Arnoldi with classical Gram-Schmidt run twice per vector (CGS2); the small
    least-squares problem is solved anew each iteration (at most max_iterations columns)."""
    beta = float(np.linalg.norm(b))
    if beta == 0.0:
        return np.zeros_like(b), 0
    if max_iterations < 1:
        return None, 0
    m = max_iterations
    V = np.empty((m + 1, len(b)))
    Z = np.empty((m, len(b)))
    H = np.zeros((m + 1, m))
    V[0] = b / beta
    e1 = np.zeros(m + 1)
    e1[0] = beta
    for j in range(m):
        Z[j] = precondition(V[j])
        w = matvec(A, Z[j])
        for _ in range(2):
            c = V[: j + 1] @ w
            w -= c @ V[: j + 1]
            H[: j + 1, j] += c
        H[j + 1, j] = np.linalg.norm(w)
        if not np.all(np.isfinite(H[: j + 2, j])):  # a non-finite tangent or solve: factorise
            return None, j + 1
        y, *_ = np.linalg.lstsq(H[: j + 2, : j + 1], e1[: j + 2], rcond=None)
        res = float(np.linalg.norm(e1[: j + 2] - H[: j + 2, : j + 1] @ y))
        if res <= rtol * beta:
            return y @ Z[: j + 1], j + 1
        if H[j + 1, j] <= 1e-14 * float(np.linalg.norm(H[: j + 2, j])):  # breakdown
            break
        V[j + 1] = w / H[j + 1, j]
    return None, j + 1
