"""The isobaric test's two steps (docs/model.md, "Solution procedure"): ramp the load at T0,
then ramp the temperature with the load held. Increments are cut back (halved) when Newton fails and grow back afterwards.
After every converged increment each observer's `on_increment(increment)` is called, in order:
recording, writing files and printing progress are observers (`tcpa.results.observers`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from ..fem.assembly import State
from ..fem.model import SolidModel
from .linear import LinearSolver
from .newton import NewtonStatus, Timings, newton

__all__ = ["Increment", "Observer", "StepFailure", "run_steps", "schedule"]


@dataclass(frozen=True)
class Increment:
    """One converged increment."""

    step: int  #: 1 = load, 2 = heat
    value: float  #: the step's parameter: load factor (step 1) or temperature (step 2)
    temperature: float  #: °C
    load: float  #: N
    status: NewtonStatus
    state: State  #: the converged state
    previous: tuple[float, State] | None = None  #: (value, state) of the increment before it in
    #: the same step: the path predictor's memory, which a checkpoint keeps
    pattern: np.ndarray | None = None  #: what the sparse pattern has grown by for contact
    #: (SolidModel.pattern_keys), which a checkpoint keeps: a resumed run then factorises the
    #: same matrices as the uninterrupted one, to the last bit
    earlier: tuple[float, State] | None = None  #: (value, state) of the increment before
    #: `previous` in the same step: the quadratic predictor's memory, which a checkpoint keeps

    @property
    def evaluation(self) -> Any:
        """The model's assembly at the converged state (residual, reaction, energy, gap)."""
        return self.status.evaluation


class Observer(Protocol):
    """Called after every converged increment."""

    def on_increment(self, increment: Increment) -> None: ...


class StepFailure(RuntimeError):
    """An increment that Newton could not converge even after the maximum cut-backs (or a run
    past its time budget). step: 1 load, 2 heat; target: the increment's end ('T = 28');
    status: Newton's last status. `tcpa.simulate` attaches the converged increments as
    `result` (a tcpa.Result) before raising it."""

    result = None

    def __init__(self, step: int, target: str, status: NewtonStatus):
        self.step, self.target, self.status = step, target, status
        last = status.residuals[-1] if status.residuals else float("nan")
        if not status.residuals:  # stopped before trying (the run's time budget)
            super().__init__(f"step {step}, stopped before the increment to {target}: {status.message}")
        else:
            super().__init__(f"step {step}, increment to {target}: Newton failed after the maximum "
                             f"cut-backs (last residual {last:.3g} N; {status.message})")


def schedule(start: float, end: float, step: float) -> list[float]:
    """Target values from start (excluded) to end (included) every `step` (last one shorter)."""
    n = int(np.ceil(abs(end - start) / step - 1e-9))
    return [start + (end - start) * min(1.0, (i + 1) * step / abs(end - start)) for i in range(n)]


def _to_first_contact(model: SolidModel, predict: Callable[[float], State], delta: float,
                      halvings: int = 12) -> State | None:
    """The path predictor shortened to where the contact surfaces first touch: predict(f) is the
    extrapolated guess at fraction f of the full one, which penetrates. The largest fraction
    (by bisection, to 2⁻¹² of it) whose deepest penetration is at most the law's smoothing δ
    (delta, mm: the problem's active_gap),
    taken at once where it lies between δ/2 and δ, so that the closest points already carry
    stiffness in the first tangent; None where no fraction above 2⁻¹² qualifies. The
    increment's first Newton step then starts at contact instead of from the last state, a
    whole temperature increment before it."""
    low, high, best = 0.0, 1.0, None
    for _ in range(halvings):
        fraction = 0.5 * (low + high)
        guess = predict(fraction)
        gap = model.min_gap(guess)
        if gap < -delta:
            high = fraction
        else:
            low, best = fraction, guess
            if gap < -0.5 * delta:
                break
    return best


def run_steps(model: SolidModel, observers: Sequence[Observer] = (),
              state: State | None = None, start: tuple[int, float] | None = None,
              previous: tuple[float, State] | None = None,
              solver: LinearSolver | None = None, timings: Timings | None = None,
              deadline: float | None = None, earlier: tuple[float, State] | None = None) -> State:
    """Run the steps of the config's test, calling every observer's on_increment(increment)
    after every converged increment. Returns the final state.

    Step 1 at T0: the load ramped to loading.load (isotonic) or the end pulled to
    loading.prestrain × L0 with its axial position held (isometric); step 2: heating to T_end
    with that load, or that length, held; step 3 (loading.cycle): cooling back to T0 in the
    same increments.

    start = (step, value), previous and earlier resume after a converged increment: value is the
    load factor in step 1 or the temperature in steps 2 and 3; previous and earlier are the
    predictor's memory (Increment.previous, Increment.earlier). deadline (time.monotonic() seconds):
    past it, the next increment attempt raises StepFailure (the converged increments stand).
    """
    cfg = model.config
    ld, opts = cfg.loading, cfg.solver
    solver = solver or LinearSolver(opts.linear_solver, opts.factor_precision)
    timings = timings if timings is not None else Timings()
    state = state or model.initial_state()

    def ramp(step: int, x0: float, targets: list[float], T_of, P_of, shift_of, previous, earlier):
        nonlocal state
        x = x0
        for target in targets:
            dx_full = target - x
            dx = dx_full
            cuts = 0
            while x != target:
                if abs(dx) >= abs(target - x) * (1 - 1e-9):
                    dx = target - x
                x_new = x + dx
                T, P, shift = T_of(x_new), P_of(x_new), shift_of(x_new)
                problem = model.problem(T, P)
                held = state if shift is None else model.hold(state, shift)
                new, status = None, None
                if deadline is not None and time.monotonic() > deadline:
                    raise StepFailure(step, f"{'load factor' if step == 1 else 'T'} = {x_new:.6g}",
                                      NewtonStatus(False, 0, message="the run's time budget is spent"))
                if previous is not None:
                    # extrapolation of the path as the first guess: quadratic, through the last
                    # three increments, in the heating and cooling while no contact point carries
                    # force; linear otherwise (the load ramp of an isometric test passes where
                    # the tangent is indefinite, and a quadratic guess overshot into it; once
                    # surfaces touch the path bends where contact points open and close). Where
                    # the guess would push surfaces through each other, it is shortened to where
                    # they first touch; once they touch, it is taken only where it lowers the
                    # potential energy below the last state's (the problem is conservative)
                    touching = model.touching(state)
                    quadratic = step > 1 and earlier is not None and not touching

                    def predict(fraction, x=x, previous=previous, earlier=earlier, dx=dx, shift=shift):
                        if quadratic:  # Newton's form of the parabola through the three values
                            xn, x1, x0 = x + fraction * dx, previous[0], earlier[0]
                            guess = model.extrapolate(state, previous[1], (xn - x) / (x - x1), earlier[1],
                                                      (xn - x) * (xn - x1) / ((x - x0) * (x - x1)),
                                                      (x - x1) / (x1 - x0))
                        else:
                            guess = model.extrapolate(state, previous[1], fraction * dx / (x - previous[0]))
                        return guess if shift is None else model.hold(guess, shift)

                    guess = predict(1.0)
                    if not touching:
                        if model.penetrates(guess):
                            guess = _to_first_contact(model, predict, problem.active_gap)
                        use = guess is not None
                    else:
                        use = problem.evaluate(guess, False).energy < problem.evaluate(held, False).energy
                    if use:
                        new, status = newton(problem, guess, opts, solver, timings)
                if status is None or not status.converged:
                    new, status = newton(problem, held, opts, solver, timings, accept_stagnation=True)
                if status.converged:
                    earlier, previous = previous, (x, state)
                    state, x = model.commit(new), (target if abs(target - x_new) < 1e-12 * max(1, abs(target)) else x_new)
                    inc = Increment(step, x, T, P, status, state, previous,
                                    model.pattern_keys(), earlier)
                    for observer in observers:
                        observer.on_increment(inc)
                    if cuts:
                        dx = min(abs(2 * dx), abs(dx_full)) * np.sign(dx_full)
                        cuts -= 1
                else:
                    cuts += 1
                    if cuts > opts.max_cutbacks:
                        raise StepFailure(step, f"{'load factor' if step == 1 else 'T'} = {x_new:.6g}",
                                          status)
                    dx = 0.5 * dx
        return x

    step0, value0 = start if start is not None else (1, 0.0)
    load = lambda x: ld.load  # noqa: E731
    if ld.mode == "isometric":  # the end's length change (mm): ramped in step 1, then held
        pull = ld.prestrain * model.length
        shift_1, shift = (lambda lam: lam * pull), (lambda x: pull)
    else:
        shift_1 = shift = lambda x: None  # noqa: E731
    if step0 == 1:
        lam_targets = [t for t in schedule(0.0, 1.0, 1.0 / ld.load_increments) if t > value0 + 1e-12]
        ramp(1, value0, lam_targets, lambda lam: ld.T0, lambda lam: lam * ld.load, shift_1, previous,
             earlier)
        step0, value0, previous, earlier = 2, ld.T0, None, None
    if step0 == 2:
        T_targets = [t for t in schedule(ld.T0, ld.T_end, ld.temperature_step)
                     if (t - value0) * np.sign(ld.T_end - ld.T0) > 1e-9]
        ramp(2, value0, T_targets, lambda T: T, load, shift, previous, earlier)
        step0, value0, previous, earlier = 3, ld.T_end, None, None
    if ld.cycle:
        T_targets = [t for t in schedule(ld.T_end, ld.T0, ld.temperature_step)
                     if (t - value0) * np.sign(ld.T0 - ld.T_end) > 1e-9]
        ramp(3, value0, T_targets, lambda T: T, load, shift, previous, earlier)
    return state
