"""The stepping loop on the toy problem: the schedule, the path predictor, cut-backs that halve
an increment Newton cannot follow and grow it back, StepFailure after the maximum cut-backs, and
the observers called once per converged increment in order."""

import numpy as np
import pytest

from tcpa.solve.linear import LinearSolver
from tcpa.solve.stepping import StepFailure, run_steps, schedule
from tests.solve.toy import ToyModel, ToyProblem, toy_config


def test_schedule_hits_the_end_with_a_shorter_last_increment():
    assert schedule(23.0, 33.0, 5.0) == [28.0, 33.0]
    assert schedule(23.0, 34.0, 5.0) == [28.0, 33.0, 34.0]
    assert schedule(0.0, 1.0, 0.25) == [0.25, 0.5, 0.75, 1.0]
    assert schedule(90.0, 23.0, 30.0) == [60.0, 30.0, 23.0]  # cooling


class Log:
    def __init__(self):
        self.seen = []

    def on_increment(self, inc):
        self.seen.append((inc.step, inc.value, float(inc.state.x[0]), inc.status.converged))


def test_increments_too_large_for_newton_are_cut_back_and_grow_again():
    # plain Newton on arctan(x - T) from x = T - ΔT diverges for ΔT > 1.39: the first 5 °C
    # increment fails, then 2.5, and 1.25 converges; the next try doubles (2.5 °C), and from then
    # on the path predictor (exact for x = T) starts Newton at the answer
    model = ToyModel(toy_config())
    a, b = Log(), Log()
    end = run_steps(model, [a, b], solver=LinearSolver("superlu"))
    assert a.seen == b.seen  # every observer, every increment, in order
    tried = [float(T) for T, _ in model.problems]
    assert tried == [23.0, 28.0, 25.5, 24.25, 26.75, 28.0, 33.0]
    assert [(s, v) for s, v, _, _ in a.seen] == [(1, 1.0), (2, 24.25), (2, 26.75), (2, 28.0), (2, 33.0)]
    assert all(x == pytest.approx(v, abs=1e-7) for s, v, x, _ in a.seen if s == 2)
    assert end.x == pytest.approx([33.0, 33.0], abs=1e-7)


def test_too_few_cutbacks_raise_step_failure_with_the_target():
    model = ToyModel(toy_config(max_cutbacks=1))
    log = Log()
    with pytest.raises(StepFailure, match=r"step 2, increment to T = 25.5"):
        run_steps(model, [log], solver=LinearSolver("superlu"))
    assert [s[0] for s in log.seen] == [1]  # the load step converged and was observed


def test_the_predictor_extrapolates_the_path():
    # with line search and small steps Newton converges from anywhere; the predictor's guess
    # x + Δ (x - x_prev) is exact for x = T, so from the second heating increment on Newton
    # starts at the answer (no iteration)
    model = ToyModel(toy_config(line_search=True))
    model.config = model.config.replace(**{"loading.temperature_step": 1.0})
    log = Log()

    class Iterations:
        def __init__(self):
            self.n = []

        def on_increment(self, inc):
            self.n.append(inc.status.iterations)

    it = Iterations()
    run_steps(model, [log, it], solver=LinearSolver("superlu"))
    assert it.n[2:] == [0] * (len(it.n) - 2)
    assert it.n[1] > 0
    assert np.isclose(log.seen[-1][2], 33.0)


class Parabola(ToyModel):
    """The toy whose path bends: x = T + (T - 23)² / 10."""

    def problem(self, T: float, P: float) -> ToyProblem:
        self.problems.append((T, P))
        return ToyProblem(np.full(2, T + (T - 23.0) ** 2 / 10.0))


def _iterations(model, step: int) -> list[int]:
    """Newton's iterations at each converged increment of the step."""
    n = []

    class Iterations:
        def on_increment(self, inc):
            if inc.step == step:
                n.append(inc.status.iterations)

    run_steps(model, [Iterations()], solver=LinearSolver("superlu"))
    return n


def test_in_the_heating_the_predictor_follows_the_parabola_through_the_last_three_increments():
    # exact for a quadratic path, unevenly spaced too (the last increment is half as long): from
    # the third heating increment on Newton starts at the answer. The linear guess misses the
    # parabola by 1 °C² / 10 = 0.1 at every increment (0.05 at the last), so it iterates.
    cfg = toy_config(line_search=True).replace(**{"loading.temperature_step": 1.0,
                                                  "loading.T_end": 28.5})
    n = _iterations(Parabola(cfg), 2)
    assert len(n) == 6 and n[0] > 0 and n[1] > 0
    assert n[2:] == [0, 0, 0, 0]
    # touching surfaces: the linear guess (taken where it lowers the energy), iterations throughout
    touching = Parabola(cfg)
    touching.touching = lambda state: True
    assert all(k > 0 for k in _iterations(touching, 2))


def test_the_load_ramp_extrapolates_linearly():
    # the load step's path x = T0 + λ² (a quadratic in the load factor): the guess stays linear
    # there, so every load increment iterates, exact as a parabola would be
    class Pulled(ToyModel):
        def problem(self, T, P):
            self.problems.append((T, P))
            return ToyProblem(np.full(2, T + (P / 10.0) ** 2))

    cfg = toy_config(line_search=True).replace(**{"loading.load": 10.0, "loading.load_increments": 5})
    loads = _iterations(Pulled(cfg), 1)
    assert len(loads) == 5 and all(k > 0 for k in loads)


class Touching(ToyModel):
    """The toy as if its surfaces touched, with a predictor that overshoots the path tenfold."""

    def touching(self, state) -> bool:
        return True

    def extrapolate(self, state, previous, factor, earlier=None, curvature=0.0, ratio=1.0):
        return super().extrapolate(state, previous, 10.0 * factor)


def test_once_surfaces_touch_the_guess_is_taken_only_where_it_lowers_the_energy():
    # exact predictor while touching: its energy (the minimum) is below the last state's, Newton
    # starts there and needs no iteration
    exact = ToyModel(toy_config(line_search=True))
    exact.touching = lambda state: True
    starts = []

    class Iterations:
        def on_increment(self, inc):
            starts.append(inc.status.iterations)

    exact.config = exact.config.replace(**{"loading.temperature_step": 1.0})
    run_steps(exact, [Iterations()], solver=LinearSolver("superlu"))
    assert starts[2:] == [0] * (len(starts) - 2)
    # the tenfold overshoot lies far up the energy: Newton starts from the last state instead
    # (plain Newton from the overshoot, 9 °C off, would diverge and cost a cut-back)
    model = Touching(toy_config())
    model.config = model.config.replace(**{"loading.temperature_step": 1.0})
    log = Log()
    run_steps(model, [log], solver=LinearSolver("superlu"))
    assert [v for s, v, _, _ in log.seen if s == 2] == [24.0 + k for k in range(10)]


class Wall(ToyModel):
    """The toy with a wall at x = 25.6 in the way of its path x = T: a gap 25.6 - max(x), the
    law's smoothing δ = 0.1 and a step limit of 0.05 (the residual does not see the wall)."""

    wall, delta, limit = 25.6, 0.1, 0.05

    def problem(self, T: float, P: float):
        p = super().problem(T, P)
        p.active_gap = self.delta
        self.problems[-1] = (T, P, p)
        return p

    def min_gap(self, state) -> float:
        return self.wall - float(state.x.max())

    def touching(self, state) -> bool:
        return self.min_gap(state) < self.delta

    def penetrates(self, state) -> bool:
        return self.min_gap(state) < -self.limit


def test_a_guess_through_a_surface_is_shortened_to_where_it_touches():
    # from x = 25 (gap 0.6, not touching) the guess for T = 26 would go 0.4 through the wall;
    # bisection on its fraction stops at the first fraction whose gap lies in [-δ, -δ/2]:
    # 0.5 (gap +0.1), 0.75 (-0.15, too deep), 0.625 (-0.025, not yet), 0.6875 (-0.0875)
    model = Wall(toy_config(line_search=True))
    model.config = model.config.replace(**{"loading.temperature_step": 1.0})
    log = Log()
    run_steps(model, [log], solver=LinearSolver("superlu"))
    first = {T: p.evaluations[0] for T, _, p in model.problems}
    assert first[26.0] == pytest.approx([25.6875, 25.6875], abs=1e-12)
    assert first[25.0] == pytest.approx([25.0, 25.0], abs=1e-12)  # the exact, open guess
    assert first[27.0] == pytest.approx([27.0, 27.0], abs=1e-12)  # touching: lower energy
    assert log.seen[-1][2] == pytest.approx(33.0, abs=1e-7)
