"""Observers of a run that write or print: the result folder's files, the checkpoint and the
progress lines. Each is told `start(run)` before the first increment, `on_increment(increment)`
after each converged one and `finish(result)` at the end (also after a failure); `run` is the
`RunContext` (model, resolved config, the recorder of the curve so far)."""

from __future__ import annotations

import io
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, to_toml
from .curve import RECORD_COLUMNS, CurveRecorder
from .files import plot_stroke, write_atomic, write_curve, write_json
from .xdmf import FieldWriter, mesh_cells

__all__ = ["Checkpoint", "Checkpointer", "ResultWriter", "ResumeError", "RunContext"]


class ResumeError(RuntimeError):
    pass


@dataclass
class RunContext:
    """What observers may read of the run they observe."""

    model: Any  #: the tcpa.fem.model.SolidModel
    config: Config  #: the resolved config
    key: str  #: the run's identity (resolved config and code version)
    recorder: CurveRecorder
    started: float = field(default_factory=time.perf_counter)  #: perf_counter() at the start
    resumed_fields: int = 0  #: field increments already in a resumed folder's fields.h5


class ResultWriter:
    """The result folder of `tcpa run`: config.resolved.toml at the start, curve.csv and the
    fields after every increment, summary.json and stroke.png at the end (docs/model.md, "The
    library and the result files")."""

    def __init__(self, out_dir: str | Path, xdmf: bool = True, plot: bool = True):
        self.out = Path(out_dir)
        self.xdmf, self.plot = xdmf, plot
        self.fields: FieldWriter | None = None

    def start(self, run: RunContext) -> None:
        self.run = run
        self.out.mkdir(parents=True, exist_ok=True)
        self.write_config(run.config)
        # the header (and a resumed run's rows), so that even a first-increment failure leaves a curve
        write_curve(self.out / "curve.csv", run.recorder.curve())
        if self.xdmf:
            self.open_fields(run.model, run.resumed_fields)

    def write_config(self, config: Config) -> None:
        write_atomic(self.out / "config.resolved.toml",
                     "# the fully resolved configuration of this run\n" + to_toml(config, comments=False))

    def open_fields(self, model, keep: int) -> None:
        """Start fields.xdmf + .h5 (keep > 0: reopen a resumed run's, keeping that many)."""
        cells, cell_data = mesh_cells(model)
        self.fields = FieldWriter(self.out / "fields.xdmf", model.mesh.nodes, cells, cell_data,
                                  keep=keep, point_fields=tuple(model.field_names))

    def on_increment(self, inc) -> None:
        rec = self.run.recorder
        write_curve(self.out / "curve.csv", rec.curve())
        if self.fields is not None:
            self.fields.add(float(len(rec.records)), inc.state.u, inc.temperature, rec.point_data)

    def write_fields(self, history) -> None:
        """Write recorded fields [(increment, T, u, point data)] (Result.save)."""
        for k, T, u, point_data in history:
            self.fields.add(float(k + 1), u, T, point_data)

    def finish(self, result) -> None:
        """curve.csv once more (an interrupt between the recorder and this writer must not leave
        it one increment short of the summary), summary.json, stroke.png (output.plot) and
        coil.png (output.render)."""
        write_curve(self.out / "curve.csv", result.curve)
        write_json(self.out / "summary.json", result.summary)
        heat = result.curve[(result.curve["step"] == 2) & result.curve["stroke_percent"].notna()]
        if self.plot and len(heat):
            cfg = result.config
            g, ld = cfg.geometry, cfg.loading
            test = (f"P {ld.load:g} N" if ld.mode == "isotonic"
                    else f"isometric, prestrain {100 * ld.prestrain:g} %")
            plot_stroke(self.out / "stroke.png", result.curve,
                        f"D {g.coil_diameter:g}, d {g.fiber_diameter:g}, p {g.pitch:g} mm, "
                        f"α_f {cfg.twist.surface_angle:g}°, {cfg.twist.chirality}, {test}", ld.mode)
        if result.config.output.render:
            # coil.png (tcpa.render); a picture never costs a run its results: a failure is one
            # warning line, and no earlier run's picture is left to stand for this one
            try:
                from ..render import render_coil

                render_coil(result, self.out / "coil.png")
            except Exception as exc:  # noqa: BLE001 - whatever VTK or the data raise
                (self.out / "coil.png").unlink(missing_ok=True)
                line = f"{type(exc).__name__}: {exc}".splitlines()[0]
                print(f"tcpa: warning: coil.png not written: {line}", file=sys.stderr, flush=True)


@dataclass
class Checkpoint:
    """A converged increment to resume from: the curve's records, the loaded length, where the
    steps stand and the state (with the predictor's previous and earlier states)."""

    records: list[dict]
    L_loaded: float | None
    start: tuple[int, float]  #: (step, value): load factor in step 1, temperature in step 2
    state: Any
    previous: tuple[float, Any] | None
    n_fields: int
    pattern: np.ndarray | None = None  #: the sparse pattern's growth (Increment.pattern)
    earlier: tuple[float, Any] | None = None  #: the predictor's earlier state (Increment.earlier)

    @classmethod
    def load(cls, path: str | Path, key: str) -> "Checkpoint":
        """Read checkpoint.npz; ResumeError if it belongs to another config or code version."""
        ck = dict(np.load(path))
        if str(ck["key"]) != key:
            raise ResumeError(f"{path} belongs to another configuration or code version; "
                              "run without --resume (or into another folder)")
        if "rows" in ck:  # the positional layout of earlier versions
            names = ["step", "temperature", "load", "length", "rotation_deg", "newton_iterations",
                     "twist_rate", "axial_strain", "torque", "contact_force", "contact_points", "min_gap"]
            rows = ck["rows"].reshape(-1, len(names))
            table = {n: rows[:, i] for i, n in enumerate(names)}
        else:
            names = [k.removeprefix("curve.") for k in ck if k.startswith("curve.")]
            table = {n: ck[f"curve.{n}"] for n in names}
        if "force" not in table:  # earlier versions ran isotonic tests only: the force is the load
            table["force"] = table["load"]
        n = len(table["step"])
        records = [{c: (int(table[c][i]) if c in ("step", "newton_iterations") else float(table[c][i]))
                    for c in table} for i in range(n)]
        L = ck["L_loaded"]
        return cls(records, float(L[0]) if len(L) else None, (int(ck["step"]), float(ck["value"])),
                   checkpoint_state(ck), _read_path_point(ck, "prev"), int(ck["n_fields"]),
                   ck.get("pattern_keys"), _read_path_point(ck, "earlier"))


def _path_point_arrays(prefix: str, point: tuple[float, Any]) -> dict[str, np.ndarray]:
    """A predictor's (value, state) as checkpoint arrays: PREFIX_value, _u, _u_ref and _psi."""
    value, state = point
    return {f"{prefix}_value": np.array(value), f"{prefix}_u": state.u,
            f"{prefix}_u_ref": state.u_ref, f"{prefix}_psi": state.psi}


def _read_path_point(ck, prefix: str) -> tuple[float, Any] | None:
    """The (value, state) that _path_point_arrays wrote under prefix (None where it did not)."""
    from ..fem.assembly import State

    if f"{prefix}_u" not in ck:
        return None
    return (float(ck[f"{prefix}_value"]),
            State(ck[f"{prefix}_u"], ck[f"{prefix}_u_ref"], ck[f"{prefix}_psi"]))


def checkpoint_state(ck) -> Any:
    """The converged state a checkpoint's arrays hold (with its friction anchors, if any)."""
    from ..fem.assembly import State
    from ..fem.contact import Anchors

    history = Anchors(ck["anchor_keys"], ck["anchor_xi"]) if "anchor_keys" in ck else None
    return State(ck["u"], ck["u_ref"], ck["psi"], history)


class Checkpointer:
    """checkpoint.npz after every converged increment (atomically), keyed by field name so that
    a new curve column shifts nothing; `tcpa run --resume` continues from it."""

    def __init__(self, path: str | Path, fields: "ResultWriter | None" = None):
        self.path = Path(path)
        self.fields = fields  #: the writer whose fields.h5 grows beside it, if any

    def start(self, run: RunContext) -> None:
        self.run = run

    def on_increment(self, inc) -> None:
        rec = self.run.recorder
        writer = self.fields.fields if self.fields is not None else None
        save_checkpoint(self.path, self.run.key, rec.records, rec.extra, rec.L_loaded, inc,
                        len(writer.times) if writer is not None else 0)


def save_checkpoint(path: Path, key: str, records: list[dict], extra: tuple[str, ...],
                    L_loaded: float | None, inc, n_fields: int) -> None:
    """checkpoint.npz of a converged increment: the curve's records by column (the common ones
    and the model's extra), the loaded length (mm), where the steps stand, the state and the
    predictor's previous and earlier states."""
    arrays = {f"curve.{c}": np.array([r[c] for r in records], dtype=float)
              for c in list(RECORD_COLUMNS) + list(extra)}
    state = inc.state
    arrays.update(key=np.array(key), L_loaded=np.array([] if L_loaded is None else [L_loaded]),
                  step=np.array(inc.step), value=np.array(inc.value), u=state.u, u_ref=state.u_ref,
                  psi=state.psi, n_fields=np.array(n_fields))
    if inc.pattern is not None:
        arrays.update(pattern_keys=inc.pattern)
    if state.history is not None:  # friction anchors: resuming continues from the same ones
        arrays.update(anchor_keys=state.history.keys, anchor_xi=state.history.xi)
    for prefix, point in (("prev", inc.previous), ("earlier", inc.earlier)):
        if point is not None:
            arrays.update(_path_point_arrays(prefix, point))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(path, buf.getvalue())
