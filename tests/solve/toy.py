"""A toy problem for the solver's tests: one unknown x per component with the residual
arctan(x - target) (energy (x - t) arctan(x - t) - ln(1 + (x - t)²) / 2). Plain Newton from
|x - t| > 1.3917 diverges (the classical example), so increments too large must be cut back;
the solver sees only the Problem protocol."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from tcpa.config import Config, Loading, Solver
from tests.support import TIGHT_NEWTON


@dataclass
class ToyState:
    x: np.ndarray
    u_ref: np.ndarray = field(default_factory=lambda: np.zeros(3))
    psi: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass
class ToyEvaluation:
    residual: np.ndarray
    tangent: np.ndarray | None
    energy: float
    gap: float = np.inf
    force_scale: float = 0.0
    active: object = None


@dataclass
class ToyProblem:
    target: np.ndarray
    max_penetration: float = np.inf
    active_gap: float = -np.inf
    conservative: bool = True
    evaluations: list = field(default_factory=list)

    def evaluate(self, state: ToyState, want_tangent: bool) -> ToyEvaluation:
        d = state.x - self.target
        self.evaluations.append(state.x.copy())
        return ToyEvaluation(np.arctan(d), 1.0 / (1.0 + d**2) if want_tangent else None,
                             float((d * np.arctan(d) - 0.5 * np.log1p(d**2)).sum()))

    def update(self, state: ToyState, du: np.ndarray, step: float) -> ToyState:
        return ToyState(state.x + step * du)

    def matrices(self, tangent: np.ndarray):
        K = sp.diags(tangent).tocsr()
        return K, K


@dataclass
class ToyModel:
    """What the stepping loop needs of a model: x follows the temperature (x = T)."""

    config: Config
    problems: list = field(default_factory=list)

    def initial_state(self) -> ToyState:
        return ToyState(np.full(2, self.config.loading.T0))

    def problem(self, T: float, P: float) -> ToyProblem:
        p = ToyProblem(np.full(2, T))
        self.problems.append((T, P))
        return p

    def touching(self, state) -> bool:
        return False

    def penetrates(self, state) -> bool:
        return False

    def extrapolate(self, state, previous, factor, earlier=None, curvature=0.0, ratio=1.0):
        guess = state.x + factor * (state.x - previous.x)
        if earlier is not None:
            guess = guess + curvature * ((state.x - previous.x) - ratio * (previous.x - earlier.x))
        return ToyState(guess)

    def commit(self, state):
        return state  # no history

    def pattern_keys(self):
        return None  # a dense problem: no sparse pattern to grow


def toy_config(**solver) -> Config:
    # these tests follow the iterations to the root's last digits
    opts = dict(line_search=False, refactor_ratio=0.0, linear_solver="superlu", max_iterations=30,
                **TIGHT_NEWTON)
    opts.update(solver)
    return Config(loading=Loading(load=0.0, T0=23.0, T_end=33.0, temperature_step=5.0,
                                  load_increments=1), solver=Solver(**opts))
