"""A run's results as an object: the curve (DataFrame), the summary, the resolved config, the
model and the final state, with the plot, the fields as meshio meshes, and saving to and loading
from a result folder (docs/model.md, "The library and the result files")."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np

from ..config import Config
from .curve import DERIVED_COLUMNS
from .files import CURVE_COLUMNS, INTEGER_COLUMNS, read_curve, stroke_axes
from .xdmf import mesh_cells, meshio_module, read_fields

__all__ = ["Result", "load"]


class Result:
    """What `tcpa.simulate` returns (and `tcpa.load` reads back from a folder).

    Attributes:
        curve: pandas DataFrame, one row per converged increment, curve.csv's columns (units:
            °C, N, mm, %, degrees; NaN where a value does not apply).
        summary: dict, what summary.json holds (inputs, mesh size, DOF, timings in s, peak
            stroke in %, versions).
        config: the resolved tcpa.Config (every preset value filled in).
        state: the final converged state (`u` (n_nodes, 3) mm, `u_ref` mm, `psi` rad), or None
            for a folder without a checkpoint.

    Example:
        >>> res = tcpa.simulate(tcpa.Config.default())        # doctest: +SKIP
        >>> res.curve[["temperature", "stroke_percent"]].tail(1)  # doctest: +SKIP
        >>> res.plot(); res.save("results")                   # doctest: +SKIP
    """

    def __init__(self, curve, summary: dict, config: Config, model=None, state=None,
                 history: list | None = None, last=None, key: str | None = None,
                 folder: Path | None = None):
        self.curve = curve
        self.summary = summary
        self.config = config
        self.state = state
        self._model = model
        self._history = history  #: [(increment index, T, u, point data)] kept in memory
        self._last = last  #: the last converged increment (for the checkpoint)
        self._key = key
        self._folder = folder  #: the folder it was loaded from

    @property
    def completed(self) -> bool:
        """Whether every increment up to loading.T_end converged."""
        return bool(self.summary.get("completed"))

    @property
    def model(self):
        """The discrete model (mesh, node groups, quadrature, material frames); a loaded result
        builds it again from its config on first use."""
        if self._model is None:
            from ..fem.model import build_model

            self._model = build_model(self.config)
        return self._model

    def final(self, column: str = "stroke_percent") -> float:
        """The last increment's value of a curve column (NaN without increments)."""
        return float(self.curve[column].iloc[-1]) if len(self.curve) else math.nan

    def plot(self, ax=None, **style):
        """Stroke (%; isotonic) or the held end's force (N; isometric) against temperature (°C),
        heating and cooling branches apart, on ax (a new pyplot figure if None); style: keyword
        arguments of Axes.plot (label, color, ...). Returns the axes."""
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots(figsize=(5.5, 4))
        stroke_axes(ax, self.curve, mode=self.config.loading.mode, **style)
        return ax

    def render(self, path: str | Path | None = None, at: float | None = None,
               color: str = "displacement"):
        """The coil undeformed and heated side by side (tcpa.render.render_coil): the increment
        nearest the temperature `at` (°C; default the last), coloured by 'displacement' (u_z),
        'annulus' or 'contact_pressure'; a PNG at path if given. Returns the picture,
        (height, width, 3) uint8.

        Example:
            >>> res.render("coil.png", at=90.0)   # doctest: +SKIP
        """
        from ..render import render_coil

        return render_coil(self, path, at=at, color=color)

    def fields(self, final: bool = False):
        """The fields as meshio meshes, one per increment (or only the last with final=True):
        the reference mesh with point data 'displacement' (mm) and 'temperature' (°C), contact
        gap and pressure where contact is on, and cell data annulus, core and a1. In memory for a
        run of this process (all increments it computed), read from fields.h5 for a loaded
        folder."""
        if self._history is not None:
            meshes = [self._mesh(T, u, pd) for _, T, u, pd in
                      (self._history[-1:] if final else self._history)]
        elif self._folder is not None and (self._folder / "fields.h5").exists():
            meshes = read_fields(self._folder / "fields.h5")
            meshes = meshes[-1:] if final else meshes
        else:
            meshes = []
        return meshes[-1] if final and meshes else (None if final else meshes)

    def _mesh(self, T: float, u: np.ndarray, point_data: dict):
        cells, cell_data = mesh_cells(self.model)
        pd = {"displacement": u, "temperature": np.full(len(u), T), **point_data}
        return meshio_module().Mesh(self.model.mesh.nodes, cells, point_data=pd, cell_data=cell_data)

    def save(self, out_dir: str | Path) -> Path:
        """Write the result folder `tcpa run` writes: curve.csv, summary.json, stroke.png,
        fields.xdmf + fields.h5 (per config.output) and config.resolved.toml, and checkpoint.npz
        for a run of this process. Returns the folder."""
        from .observers import ResultWriter, save_checkpoint

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        writer = ResultWriter(out, self.config.output.xdmf, self.config.output.plot)
        writer.write_config(self.config)
        if self.config.output.xdmf:
            if self._history is not None:
                writer.open_fields(self.model, 0)
                writer.write_fields(self._history)
            elif self._folder is not None and (self._folder / "fields.h5").exists() \
                    and self._folder.resolve() != out.resolve():
                for name in ("fields.xdmf", "fields.h5"):
                    shutil.copy2(self._folder / name, out / name)
        writer.finish(self)
        if self._last is not None and self._history is not None:
            extra = tuple(c for c in self.curve.columns if c not in CURVE_COLUMNS)
            written = len(writer.fields.times) if writer.fields is not None else 0
            save_checkpoint(out / "checkpoint.npz", self._key, _records(self.curve), extra,
                            self.summary.get("length_loaded_mm"), self._last,
                            written if written == len(self.curve) else 0)
        return out


def _records(curve) -> list[dict]:
    """The curve's rows as the recorder's records (the derived columns left out)."""
    cols = [c for c in curve.columns if c not in DERIVED_COLUMNS]
    return [{c: (int(v) if c in INTEGER_COLUMNS and c != "contact_points" else float(v))
             for c, v in zip(cols, row)} for row in curve[cols].itertuples(index=False)]


def load(folder: str | Path) -> Result:
    """Read a result folder back (`tcpa run`'s or `Result.save`'s, also an earlier version's
    where its columns allow): curve.csv as the curve, summary.json, config.resolved.toml as the
    config, and the final state from checkpoint.npz when there is one.

    Example:
        >>> res = tcpa.load("results")   # doctest: +SKIP
        >>> res.curve["stroke_percent"].max()  # doctest: +SKIP
    """
    from ..config import load_config

    folder = Path(folder)
    if not (folder / "curve.csv").exists():
        raise FileNotFoundError(f"{folder}: no curve.csv (not a tcpa result folder)")
    curve = read_curve(folder / "curve.csv")
    summary = json.loads((folder / "summary.json").read_text()) if (folder / "summary.json").exists() else {}
    config = load_config(folder / "config.resolved.toml")
    state = None
    ck = folder / "checkpoint.npz"
    if ck.exists():
        from .observers import checkpoint_state

        with np.load(ck) as z:
            state = checkpoint_state(z)
    return Result(curve, summary, config, state=state, key=summary.get("config_hash"), folder=folder)
