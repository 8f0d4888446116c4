"""Newton against the problem protocol alone (the toy arctan problem): quadratic convergence
from near the root, the evaluation of the returned state, divergence reported, and the step
shortened where a unilateral constraint's gap would be overrun."""

import numpy as np
import pytest
import scipy.sparse as sp

from tcpa.solve.linear import LinearSolver
from tcpa.solve.newton import Timings, _progressing, newton
from tests.solve.toy import ToyEvaluation, ToyProblem, ToyState, toy_config


def _newton(problem, x0, **solver):
    # SuperLU counts no flops: with a threshold above 0, GMRES only where a test asks for it
    solver.setdefault("krylov_min_gflop", 1.0)
    return newton(problem, ToyState(np.array(x0, dtype=float)), toy_config(**solver).solver,
                  LinearSolver("superlu"), Timings())


def test_converges_quadratically_and_returns_the_evaluation_of_its_state():
    p = ToyProblem(np.array([1.0, -2.0]))
    new, status = _newton(p, [1.5, -1.0])
    assert status.converged
    assert new.x == pytest.approx([1.0, -2.0], abs=1e-10)
    r = status.residuals
    assert all(r[k + 1] <= 2.0 * r[k] ** 2 for k in range(1, len(r) - 1) if r[k] > 1e-6)
    assert np.array_equal(status.evaluation.residual, np.arctan(new.x - p.target))


def test_plain_newton_from_far_away_diverges_and_says_so():
    new, status = _newton(ToyProblem(np.array([0.0])), [2.0])
    assert not status.converged
    assert status.message and status.evaluation is None
    assert new.x == pytest.approx([2.0])  # the input state comes back


def test_line_search_brings_it_home():
    new, status = _newton(ToyProblem(np.array([0.0])), [2.0], line_search=True)
    assert status.converged and abs(new.x[0]) < 1e-9


class Misleading(ToyProblem):
    """The arctan problem with an 'energy' that falls the farther x goes from its root: not the
    residual's potential (as friction's incremental potential is not quite)."""

    def evaluate(self, state, want_tangent):
        ev = super().evaluate(state, want_tangent)
        return ToyEvaluation(ev.residual, ev.tangent, -1e6 * float(np.abs(state.x).sum()))


@pytest.mark.parametrize("conservative", [True, False])
def test_the_line_search_trusts_the_energy_only_of_a_conservative_problem(conservative):
    # from x = 2 the full Newton step overshoots to |x| > 2 (the residual grows), yet lowers the
    # misleading energy: taken as a potential, it lets the step through and Newton diverges;
    # judged by the residual alone, the step is halved and Newton converges
    p = Misleading(np.array([0.0]), conservative=conservative)
    new, status = _newton(p, [2.0], line_search=True)
    assert status.converged is not conservative
    if not conservative:
        assert abs(new.x[0]) < 1e-9


class Relaxed(ToyProblem):
    """The arctan problem with its tangent `factor` times too stiff: Newton converges linearly,
    the error shrinking by 1 - 1/factor per iteration."""

    factor = 2.0

    def evaluate(self, state, want_tangent):
        ev = super().evaluate(state, want_tangent)
        return ToyEvaluation(ev.residual, None if ev.tangent is None else self.factor * ev.tangent, ev.energy)


class Creeping(Relaxed):
    factor = 1000.0


def test_steady_progress_at_the_iteration_limit_goes_on_and_creeping_does_not():
    # halving the residual per iteration, 20 iterations do not reach 1e-8 of it, 28 do: Newton
    # goes on past the limit rather than failing (the increment would be cut back and redone)
    new, status = _newton(Relaxed(np.array([0.0])), [0.5], max_iterations=20)
    assert status.converged and 20 < status.iterations <= 40 and abs(new.x[0]) < 1e-8
    # falling by 0.1 % per iteration is no progress worth waiting for: it stops at the limit
    _, status = _newton(Creeping(np.array([0.0])), [0.5], max_iterations=20)
    assert not status.converged and status.iterations == 20
    assert all(b < a for a, b in zip(status.residuals, status.residuals[1:]))


class Uneven(Relaxed):
    """A tangent alternately 2.5 times too soft (the step overshoots: the error grows 1.5-fold
    and changes sign) and 5 % too stiff (the error falls 20-fold), as when contact points switch
    on and off from one iteration to the next: the residual rises and falls, and falls."""

    tangents = 0

    def evaluate(self, state, want_tangent):
        if want_tangent:
            self.tangents += 1
            self.factor = 0.4 if self.tangents % 2 else 1.05
        return super().evaluate(state, want_tangent)


def test_uneven_progress_at_the_iteration_limit_goes_on_and_a_stall_does_not():
    # the residual is not monotone, so the steady rule does not apply; its last value is the
    # lowest and far below the lowest before the last 5 iterations: Newton goes on and converges
    new, status = _newton(Uneven(np.array([0.0])), [0.5], max_iterations=10, refactor_ratio=0.0,
                          line_search=False)
    r = status.residuals
    assert any(b > a for a, b in zip(r, r[1:]))  # it does rise on the way
    assert status.converged and 10 < status.iterations <= 20 and abs(new.x[0]) < 1e-8
    # the rule itself: the coil's closing increment at 103 °C (its last 21 residuals, N) goes on;
    # a residual back at an earlier low, or a new low not half the earlier one, does not
    closing = [1.9, 1.5, 1.3, 1.2, 1.2, 1.2, 1.2, 1.1, 1.1, 1.1, 0.68, 0.33, 0.32, 0.22, 0.21,
               0.20, 0.044, 0.11, 0.009, 0.04, 6.5e-4]
    assert _progressing(closing)
    assert not _progressing(closing[:-1] + [0.009])
    assert not _progressing([1.0, 0.5, 0.3, 0.4, 0.35, 0.31, 0.33, 0.29])


class Gapped(ToyProblem):
    """The toy with a wall: gap = 1 - x (length units); a step may overrun it by at most
    max_penetration."""

    def evaluate(self, state, want_tangent):
        ev = super().evaluate(state, want_tangent)
        return ToyEvaluation(ev.residual, ev.tangent, ev.energy, float(1.0 - state.x.max()))


def test_a_step_that_would_overrun_a_gap_is_shortened():
    p = Gapped(np.array([3.0]), max_penetration=0.01)
    _newton(p, [0.0], max_iterations=1)
    # the full Newton step from 0 overshoots far past the wall at x = 1; the step is shortened
    # until the trial passes it by no more than the limit
    trials = [x[0] for x in p.evaluations[1:]]
    assert trials[0] == pytest.approx(10.0 * np.arctan(3.0))  # the full step, gap -11.5
    assert len(trials) >= 2 and 1.0 - trials[-1] >= -0.01 - 1e-12


class Floored(ToyProblem):
    """The toy with a non-smooth floor: arctan(x - t) + 1e-6 sign(x - t) has no root Newton can
    reach (it jumps across t); its force level is 1."""

    def evaluate(self, state, want_tangent):
        ev = super().evaluate(state, want_tangent)
        d = state.x - self.target
        return ToyEvaluation(ev.residual + 1e-6 * np.sign(d), ev.tangent, ev.energy, np.inf, 1.0)


def test_a_stalled_residual_below_the_force_level_is_accepted_only_when_asked():
    p = Floored(np.array([0.5]))
    opts = toy_config(line_search=True, max_iterations=12).solver
    new, status = newton(p, ToyState(np.array([0.4])), opts, LinearSolver("superlu"), Timings())
    assert not status.converged  # 1e-6 is far above atol: a plain Newton fails
    new, status = newton(p, ToyState(np.array([0.4])), opts, LinearSolver("superlu"), Timings(),
                         accept_stagnation=True)
    assert status.converged and status.stagnated and "stalled residual" in status.message
    assert abs(new.x[0] - 0.5) < 1e-5 and status.evaluation is not None
    strict = toy_config(line_search=True, max_iterations=12, stagnation_rtol=1e-7).solver
    _, status = newton(p, ToyState(np.array([0.4])), strict, LinearSolver("superlu"), Timings(),
                       accept_stagnation=True)
    assert not status.converged  # 1e-6 > 1e-7 × 1: not negligible, the increment fails


class Constrained(Gapped):
    """Gapped whose evaluations name the constraints that carry force: the same one always, or
    (changing) one more at every evaluation."""

    def __init__(self, target, changing: bool, **kw):
        super().__init__(target, **kw)
        self.changing = changing

    def evaluate(self, state, want_tangent):
        ev = super().evaluate(state, want_tangent)
        ev.active = np.arange(len(self.evaluations) if self.changing else 1)
        return ev


def test_the_factorised_tangent_is_kept_only_while_the_same_constraints_are_active():
    # modified Newton (refactor_ratio) reuses the tangent while the residual falls fast; while a
    # gap is below the problem's active_gap (contact carrying force) only as long as the same
    # constraints carry force as where it was formed (an old tangent misses the points that came
    # into contact since); where the problem does not say which, every iteration takes a fresh one
    kept = _newton(Gapped(np.array([0.5])), [0.0], refactor_ratio=0.3)[1]
    unknown = _newton(Gapped(np.array([0.5]), active_gap=2.0), [0.0], refactor_ratio=0.3)[1]
    same = _newton(Constrained(np.array([0.5]), False, active_gap=2.0), [0.0], refactor_ratio=0.3)[1]
    changing = _newton(Constrained(np.array([0.5]), True, active_gap=2.0), [0.0], refactor_ratio=0.3)[1]
    assert all(s.converged for s in (kept, unknown, same, changing))
    assert kept.factorizations < kept.iterations
    assert same.factorizations == kept.factorizations and same.iterations == kept.iterations
    assert unknown.factorizations == unknown.iterations
    assert changing.factorizations == changing.iterations


def test_new_tangents_can_go_through_the_increments_first_factors_by_gmres():
    # full Newton (a new tangent every iteration) from x0 where the arctan's slope is far from
    # the root's: with GMRES allowed everywhere, every tangent after the first is solved with
    # through the first one's factors; the same root, one factorisation
    target, x0 = np.array([1.0, -2.0]), [2.0, -1.2]
    new0, plain = _newton(ToyProblem(target), x0, line_search=True)
    new, st = _newton(ToyProblem(target), x0, line_search=True, krylov_min_gflop=0.0)
    assert plain.converged and st.converged
    assert new.x == pytest.approx(target, abs=1e-10) and new0.x == pytest.approx(target, abs=1e-10)
    assert plain.factorizations == plain.iterations > 2
    assert st.factorizations == 1 and st.krylov_iterations >= st.iterations - 1
    assert st.iterations <= plain.iterations + 1
    # one GMRES iteration cannot follow both components' slopes: each new tangent is factorised
    # after all, and the root is the same
    new1, one = _newton(ToyProblem(target), x0, line_search=True, krylov_min_gflop=0.0,
                        krylov_iterations=1)
    assert one.converged and new1.x == pytest.approx(target, abs=1e-10)
    assert one.krylov_iterations > 0 and one.factorizations > 1
    # below the flop threshold (SuperLU counts none), or with krylov_iterations = 0: factorised
    for opts in ({}, {"krylov_min_gflop": 0.0, "krylov_iterations": 0}):
        _, again = _newton(ToyProblem(target), x0, line_search=True, **opts)
        assert again.factorizations == plain.factorizations and again.krylov_iterations == 0


def test_modified_newton_keeps_a_gmres_tangent_by_gmres():
    # with the tangent kept while it cuts the residual by 0.3: where a new tangent went through
    # GMRES (exact here, two components), the iterations that keep it solve with it by GMRES too,
    # not with the older factors, so the iterates are those of the factorising run
    target, x0 = np.array([1.0, -2.0]), [2.0, -1.2]
    _, plain = _newton(ToyProblem(target), x0, line_search=True, refactor_ratio=0.3)
    new, st = _newton(ToyProblem(target), x0, line_search=True, refactor_ratio=0.3,
                      krylov_min_gflop=0.0)
    assert plain.converged and st.converged and new.x == pytest.approx(target, abs=1e-10)
    assert st.factorizations == 1 < plain.factorizations and st.krylov_iterations > 0
    big = [k for k, r in enumerate(plain.residuals) if r > 1e-4]
    assert len(big) >= 4
    assert [st.residuals[k] for k in big] == pytest.approx([plain.residuals[k] for k in big], rel=1e-2)


class Unsymmetric:
    """r(x) = A (x - t) + (x - t)³ with A = S + W: S symmetric positive definite, W skew (scaled
    by `skew`); its tangent A + 3 diag((x - t)²) is unsymmetric, and the problem offers the upper
    triangle of its symmetric part, as CalculiX's thermal law does (Equilibrium.symmetric_part)."""

    max_penetration, active_gap, conservative = np.inf, -np.inf, False

    def __init__(self, skew: float, n: int = 12):
        rng = np.random.default_rng(1)
        B = rng.normal(size=(n, n))
        W = rng.normal(size=(n, n))
        self.A = B @ B.T + n * np.eye(n) + skew * (W - W.T)
        self.t = rng.normal(size=n)

    def evaluate(self, state, want_tangent):
        d = state.x - self.t
        K = self.A + np.diag(3 * d**2) if want_tangent else None
        return ToyEvaluation(self.A @ d + d**3, K, float("nan"))

    def update(self, state, du, step):
        return ToyState(state.x + step * du)

    def matrices(self, K):
        return None, sp.csr_matrix(K)

    def symmetric_part(self, K):
        return sp.csr_matrix(np.triu(0.5 * (K + K.T)))


class Recording(LinearSolver):
    """PARDISO, recording whether each factorisation was of a symmetric matrix."""

    def __init__(self):
        super().__init__("pardiso")
        self.kinds = []

    def factorize(self, upper, full, ordering=None, precision=None):
        self.kinds.append("symmetric" if upper is not None else "unsymmetric")
        super().factorize(upper, full, ordering, precision)

    def solve(self, b, refine=2):
        self.kinds.append("solve alone")
        return super().solve(b, refine)


@pytest.mark.parametrize("skew, krylov, start, kinds, least", [
    # nearly symmetric: its symmetric part's factors do, and only ever inside GMRES (solved with
    # alone they leave the skew part out)
    (0.05, 15, 0.5, {"symmetric"}, 1),
    # GMRES fails on them: the tangent's own after all, whose factors then solve alone
    (5.0, 2, 0.5, {"symmetric", "unsymmetric", "solve alone"}, 1),
    (0.05, 0, 0.5, {"unsymmetric", "solve alone"}, 1),  # no GMRES to correct them: never
    # from far away the tangent changes much between iterations: two GMRES iterations on the
    # first tangent's symmetric factors do not solve the next one's step, but two on that
    # tangent's own symmetric factors do, so it is factorised and no unsymmetric one is needed
    (0.05, 2, 2.0, {"symmetric"}, 2),
])
def test_a_nearly_symmetric_tangent_is_factorised_by_its_symmetric_part(skew, krylov, start, kinds,
                                                                        least):
    p = Unsymmetric(skew)
    solver = Recording()
    opts = toy_config(krylov_iterations=krylov, krylov_min_gflop=0.0, refactor_ratio=0.3).solver
    new, status = newton(p, ToyState(p.t + start), opts, solver, Timings())
    assert status.converged
    assert new.x == pytest.approx(p.t, abs=1e-9)
    assert set(solver.kinds) == kinds and len(solver.kinds) >= least
    solver.release()


class Saddled:
    """E(x) = ½ xᵀ A x + ¼ Σ x⁴ - bᵀ x with A = [[1, 1.5], [1.5, 1]] (eigenvalues 2.5 and -0.5,
    a positive diagonal) and b along A's unstable direction v = (1, -1)/√2: at x = 0 the tangent
    A + 3 diag(x²) is indefinite, and the equilibria on v's line are a saddle of E near
    x = -2|b| v and minima near ±v."""

    max_penetration, active_gap, conservative = np.inf, -np.inf, True

    def __init__(self, beta: float = 0.05):
        self.A = np.array([[1.0, 1.5], [1.5, 1.0]])
        self.b = beta * np.array([1.0, -1.0]) / np.sqrt(2.0)

    def tangent(self, x):
        return self.A + np.diag(3 * x**2)

    def evaluate(self, state, want_tangent):
        x = state.x
        energy = float(0.5 * x @ self.A @ x + 0.25 * np.sum(x**4) - self.b @ x)
        return ToyEvaluation(self.A @ x + x**3 - self.b, self.tangent(x) if want_tangent else None,
                             energy)

    def update(self, state, du, step):
        return ToyState(state.x + step * du)

    def matrices(self, K):
        return sp.csr_matrix(np.triu(K)), sp.csr_matrix(K)


def test_pardiso_counts_the_negative_eigenvalues_of_a_symmetric_matrix():
    rng = np.random.default_rng(3)
    Q = np.linalg.qr(rng.normal(size=(9, 9)))[0]
    K = Q @ np.diag([-3.0, -1.0, -0.5, 0.2, 1.0, 2.0, 3.0, 4.0, 5.0]) @ Q.T
    solver = LinearSolver("pardiso")
    solver.factorize(sp.csr_matrix(np.triu(K)), sp.csr_matrix(K))
    assert solver.negative_eigenvalues == 3
    solver.factorize(None, sp.csr_matrix(K + np.triu(K, 1)))  # unsymmetric: not told
    assert solver.negative_eigenvalues is None
    assert LinearSolver("superlu").negative_eigenvalues is None
    solver.release()


@pytest.mark.parametrize("shift", [1e-4, 0.0])
def test_an_indefinite_tangent_is_shifted_and_newton_finds_the_minimum_not_the_saddle(shift):
    p = Saddled()
    opts = toy_config(indefinite_shift=shift, krylov_min_gflop=0.0).solver
    new, status = newton(p, ToyState(np.zeros(2)), opts, LinearSolver("pardiso"), Timings())
    assert status.converged
    assert np.linalg.norm(p.evaluate(new, False).residual) < 1e-8
    lowest = np.linalg.eigvalsh(p.tangent(new.x))[0]
    if shift:  # descent from the first step: the minimum on b's side, about +v
        assert status.shifts >= 1
        assert lowest > 0.0
        assert new.x @ p.b > 0.0
    else:  # the indefinite tangent's step goes uphill to the saddle
        assert status.shifts == 0
        assert lowest < 0.0


class CountsTangents:
    """Before a toy problem in the bases: counts the evaluations that assemble a tangent."""

    tangents = 0

    def evaluate(self, state, want_tangent):
        self.tangents += want_tangent
        return super().evaluate(state, want_tangent)


class Counting(CountsTangents, Unsymmetric):
    """The unsymmetric problem, counting tangents; gap: the distance to a contact face its
    evaluations report."""

    def __init__(self, skew: float, gap: float = np.inf):
        super().__init__(skew)
        self.gap = gap

    def evaluate(self, state, want_tangent):
        ev = super().evaluate(state, want_tangent)
        return ToyEvaluation(ev.residual, ev.tangent, ev.energy, gap=self.gap)


class CountingSymmetric(CountsTangents, ToyProblem):
    """The toy problem, counting tangents."""


def test_residual_differences_give_the_tangents_products():
    from tcpa.solve.newton import ResidualDifferences

    p = ToyProblem(np.array([1.0, -2.0, 0.5]))
    state = ToyState(np.array([1.7, -1.2, 0.1]))
    K = p.matrices(p.evaluate(state, True).tangent)[1]
    op = ResidualDifferences(p, state, p.evaluate(state, False).residual)
    rng = np.random.default_rng(3)
    for v in (rng.normal(size=3), 1e-6 * rng.normal(size=3), 1e4 * rng.normal(size=3)):
        assert op.apply(v) == pytest.approx(K @ v, rel=1e-6, abs=1e-7 * np.abs(K @ v).max())
    assert np.array_equal(op.apply(np.zeros(3)), np.zeros(3))


def test_new_tangents_on_a_symmetric_parts_factors_are_not_assembled_where_no_contact_is_near():
    # the nearly symmetric problem from far away: each later tangent goes to GMRES on the first
    # tangent's symmetric part's factors, known by differences of the residual, and is assembled
    # only to be factorised; the same root as with assembled tangents
    opts = toy_config(krylov_iterations=15, krylov_min_gflop=0.0, refactor_ratio=0.3).solver
    runs = {}
    for gap in (np.inf, 1.0):  # near a contact face (a finite gap) every new tangent is assembled
        p = Counting(0.05, gap)
        solver = LinearSolver("pardiso")
        new, st = newton(p, ToyState(p.t + 0.5), opts, solver, Timings())
        solver.release()
        assert st.converged and new.x == pytest.approx(p.t, abs=1e-9)
        runs[gap] = (p.tangents, st)
    (far, st_far), (near, st_near) = runs[np.inf], runs[1.0]
    assert st_far.iterations > 2 and st_far.krylov_iterations > 0
    assert far == st_far.factorizations < near


def test_a_symmetric_tangent_is_always_assembled_for_gmres():
    # tcpa's own law: GMRES on older factors multiplies by the assembled tangent, so that the
    # products carry no rounding divided by a difference step
    target, x0 = np.array([1.0, -2.0]), [2.0, -1.2]
    p = CountingSymmetric(target)
    new, st = _newton(p, x0, line_search=True, krylov_min_gflop=0.0)
    assert st.converged and new.x == pytest.approx(target, abs=1e-10)
    assert st.factorizations == 1 and st.krylov_iterations > 0 and p.tangents > st.factorizations

