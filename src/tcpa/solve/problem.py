"""What the nonlinear solver needs of a problem, and nothing more.

Newton (`tcpa.solve.newton`) drives any object with this shape: it knows residuals, tangents,
energies and step control, not stiffnesses, temperatures or loads. The finite-element model
builds one for a given load and temperature (`tcpa.fem.model.Equilibrium`).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

__all__ = ["Evaluation", "Problem"]


class Evaluation(Protocol):
    """One evaluation of a problem at a state."""

    residual: np.ndarray  #: the reduced residual (the problem's force units)
    tangent: Any  #: the tangent's data (None when not asked for); Problem.matrices reads it
    energy: float  #: the potential whose gradient is the residual
    gap: float  #: smallest gap of the problem's unilateral constraints (length; +inf if none)
    force_scale: float  #: the problem's force level (a stalled residual is judged against it)
    active: Any  #: which unilateral constraints carry force (an array; None: not known)


class Problem(Protocol):
    """A nonlinear system r(x) = 0 in the problem's reduced unknowns, conservative (r the gradient
    of the energy) unless it says otherwise."""

    @property
    def conservative(self) -> bool:
        """Whether the residual is the gradient of the evaluation's energy (False: the energy is
        only an estimate, e.g. with friction's incremental potential, and Newton's line search
        judges steps by the residual alone)."""

    @property
    def max_penetration(self) -> float:
        """Length a Newton step may push a unilateral constraint past zero gap (+inf: no limit)."""

    @property
    def active_gap(self) -> float:
        """Length: a unilateral constraint carries force where its gap is below it (-inf: none)."""

    def evaluate(self, state: Any, want_tangent: bool) -> Evaluation:
        """Residual, energy, gap and (if asked) tangent data at state."""

    def update(self, state: Any, du: np.ndarray, step: float) -> Any:
        """A new state: state advanced by step × the reduced correction du."""

    # optional: symmetric_part(tangent) -> the upper triangle of (K + Kᵀ)/2 of an unsymmetric
    # tangent close to symmetric, which Newton may factorise in its place (tcpa.solve.newton), or None
    # optional: ordering -> the linear solver's ordering for the matrices' pattern where the
    # problem knows the better one (tcpa.solve.linear.LinearSolver.factorize), or None

    def matrices(self, tangent: Any) -> tuple[Any, Any]:
        """(upper triangle or None when the tangent is not symmetric, full matrix) for the
        linear solver."""
