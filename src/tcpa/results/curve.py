"""The stroke–temperature curve in memory: an observer that records every converged increment
and the DataFrame of curve.csv's columns built from its records (the length and strains:
docs/model.md, "Mechanics")."""

from __future__ import annotations

import math

import numpy as np

from .files import CURVE_COLUMNS, INTEGER_COLUMNS

__all__ = ["CurveRecorder", "DERIVED_COLUMNS", "RECORD_COLUMNS", "curve_frame"]

#: what is recorded per increment before the strains and the stroke are derived
RECORD_COLUMNS = ("step", "temperature", "load", "length", "rotation_deg", "newton_iterations",
                  "force")
#: the curve's columns derived from the records
DERIVED_COLUMNS = ("strain_loaded", "strain_initial", "stroke_percent", "stress")


def curve_frame(records: list[dict], extra: tuple[str, ...], L0: float, L_loaded: float | None,
                area: float = 1.0):
    """The curve as a DataFrame with curve.csv's columns: strain relative to the loaded state
    (length L_loaded at the end of step 1; NaN while it is unknown) and to the undeformed length
    L0 (mm); stroke = contraction relative to the loaded state, in percent; stress = the axial
    force (N) over the fiber's cross-section area (mm²), MPa. extra: the model's own columns,
    after the common ones."""
    import pandas as pd

    columns = CURVE_COLUMNS + list(extra)
    df = pd.DataFrame.from_records(records, columns=list(RECORD_COLUMNS) + list(extra))
    length = df["length"].to_numpy(dtype=float)
    df["strain_initial"] = (length - L0) / L0
    df["stress"] = df["force"].to_numpy(dtype=float) / area
    if L_loaded is None:
        df["strain_loaded"] = np.nan
        df["stroke_percent"] = np.nan
    else:
        s = (length - L_loaded) / L_loaded
        df["strain_loaded"] = s
        df["stroke_percent"] = -100.0 * s
    df = df[columns]
    for c in columns:
        df[c] = df[c].astype(np.int64 if c in INTEGER_COLUMNS else float)
    return df


class CurveRecorder:
    """Observer: one record per converged increment (common columns and the model's own), the
    loaded length once the load step ends, and, with keep_fields, the displacement and the
    model's nodal fields of each increment (for `Result.fields()` and `Result.save`)."""

    def __init__(self, model, keep_fields: bool = True):
        self.model = model
        self.extra = tuple(model.curve_columns)
        self.L0 = model.length  #: mm, unloaded length
        self.L_loaded: float | None = None  #: mm, length at the end of the load step
        self.records: list[dict] = []
        self.keep_fields = keep_fields
        self.fields: list[tuple[int, float, np.ndarray, dict]] = []  #: (increment, T, u, point data)
        self.last = None  #: the last increment seen (its state and predictor memory)
        self.stagnated: list[dict] = []  #: increments accepted with a stalled residual

    def restore(self, records: list[dict], L_loaded: float | None) -> None:
        """Start from the records of a checkpoint (a resumed run)."""
        self.records = list(records)
        self.L_loaded = L_loaded

    def on_increment(self, inc) -> None:
        state = inc.state
        length = self.model.length_of(state)
        extra, point_data = self.model.measures(state, inc.evaluation)
        rec = dict(step=inc.step, temperature=inc.temperature, load=inc.load, length=length,
                   rotation_deg=self.model.rotation_deg(state),
                   newton_iterations=inc.status.iterations,
                   force=self.model.axial_force(inc.load, inc.evaluation))
        rec.update({c: extra.get(c, math.nan) for c in self.extra})
        self.records.append(rec)
        if inc.step == 1 and abs(inc.value - 1.0) <= 1e-9 and self.L_loaded is None:  # the load step's end
            self.L_loaded = length
        self.point_data = point_data
        if inc.status.stagnated:
            self.stagnated.append({"step": inc.step, "temperature": inc.temperature,
                                   "residual_N": inc.status.accepted_residual,
                                   "message": inc.status.message})
        if self.keep_fields:
            self.fields.append((len(self.records) - 1, inc.temperature, state.u.copy(), point_data))
        self.last = inc

    def curve(self):
        """The curve so far as a DataFrame (curve.csv's columns, NaN where a value does not
        apply)."""
        return curve_frame(self.records, self.extra, self.L0, self.L_loaded, self.model.cross_section)
