"""Small result files: the stroke–temperature curve (CSV), the run summary (JSON) and the stroke
plot (PNG), written atomically (temporary file + rename), so a reader never sees half a file."""

from __future__ import annotations

import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas

__all__ = ["CURVE_COLUMNS", "CONTACT_COLUMNS", "FIBER_COLUMNS", "INTEGER_COLUMNS", "plot_stroke",
           "new_figure", "read_curve", "stroke_axes", "write_atomic", "write_curve", "write_figure", "write_json"]

CURVE_COLUMNS = ["step", "temperature", "load", "length", "strain_loaded", "strain_initial",
                 "stroke_percent", "rotation_deg", "newton_iterations", "force", "stress"]
FIBER_COLUMNS = ["twist_rate", "axial_strain", "torque"]  #: rad/mm, -, N·mm (kind = "fiber")
CONTACT_COLUMNS = ["contact_force", "contact_points", "min_gap"]  #: N, -, mm (contact enabled)
INTEGER_COLUMNS = frozenset({"step", "newton_iterations", "contact_points"})


def write_atomic(path: Path, data: str | bytes) -> None:
    path = Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_curve(path: Path, curve: "pandas.DataFrame") -> None:
    """curve.csv: a header of the curve's columns, then one line per increment; integers as
    integers, other numbers with 10 significant digits, NaN (a value that does not apply) as an
    empty field."""
    columns = list(curve.columns)
    lines = [",".join(columns)]
    for row in curve.itertuples(index=False):
        lines.append(",".join(_cell(c, v) for c, v in zip(columns, row)))
    write_atomic(path, "\n".join(lines) + "\n")


def _cell(column: str, v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if column in INTEGER_COLUMNS:
        return str(int(v))
    return f"{float(v):.10g}"


def read_curve(path: Path) -> "pandas.DataFrame":
    """curve.csv back as a DataFrame: the integer columns as integers, the others as floats,
    empty fields as NaN."""
    import pandas as pd

    df = pd.read_csv(path)
    return df.astype({c: (np.int64 if c in INTEGER_COLUMNS else float) for c in df.columns})


def write_json(path: Path, obj: dict) -> None:
    write_atomic(path, json.dumps(obj, indent=2, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def plot_stroke(path: Path, curve: "pandas.DataFrame", title: str, mode: str = "isotonic") -> None:
    """stroke.png: the stroke (isotonic) or the blocked force (isometric) against temperature,
    heating and cooling branches apart."""
    fig = new_figure((5.5, 4))
    stroke_axes(fig.subplots(), curve, title, mode=mode, references=True)
    write_figure(path, fig)


_BRANCHES = {2: ("heating", "o-"), 3: ("cooling", "s--")}


def stroke_axes(ax, curve: "pandas.DataFrame", title: str = "", mode: str = "isotonic",
                references: bool = False, **style) -> None:
    """Draw the stroke (%; isotonic) or the axial force (N; isometric) against temperature (°C)
    on a matplotlib axes, every increment a marker, the heating branch and, where the test cools
    back, the cooling branch; with references, the loaded length at T0 (stroke 0) and the
    unloaded length (or the passive force and zero force) as dashed lines. style: keyword
    arguments of Axes.plot (label, color, ...)."""
    y = "force" if mode == "isometric" else "stroke_percent"
    cooled = bool((curve["step"] == 3).any())
    loaded = curve[curve["step"] == 1]
    if references and len(loaded):
        end = loaded.iloc[-1]
        if mode == "isometric":
            lines = [(float(end["force"]), "passive force at T0"), (0.0, "no force")]
        else:
            L_loaded = float(end["length"])
            L0 = L_loaded / (1.0 + float(end["strain_initial"]))
            lines = [(0.0, "loaded length at T0"), (100.0 * (L_loaded - L0) / L_loaded, "unloaded length")]
        seen = set()
        for value, text in lines:
            if round(value, 9) in seen:
                continue
            seen.add(round(value, 9))
            ax.axhline(value, ls="--", lw=0.8, color="0.5")
            ax.annotate(text, (0.01, value), xycoords=("axes fraction", "data"), fontsize=7,
                        color="0.35", va="bottom")
    for step, (name, fmt) in _BRANCHES.items():
        branch = curve[(curve["step"] == step) & curve[y].notna()]
        if not len(branch):
            continue
        if step == 2 and len(loaded) and loaded[y].notna().iloc[-1]:  # from the loaded state at T0
            branch = pd_concat(loaded.iloc[-1:], branch)
        kw = {"ms": 3, **style}
        if cooled:
            kw["label"] = f"{style['label']}, {name}" if "label" in style else name
        ax.plot(branch["temperature"].to_numpy(), branch[y].to_numpy(), fmt, **kw)
    ax.set_xlabel("temperature (°C)")
    ax.set_ylabel("axial force on the held end (N)" if mode == "isometric"
                  else "stroke (% contraction of the loaded length)")
    if cooled:
        ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def pd_concat(a, b):
    import pandas as pd

    return pd.concat([a, b])


def new_figure(size: tuple[float, float]):
    """A matplotlib Figure drawn by the Agg canvas, outside pyplot: writing a result file
    neither switches the caller's backend (a notebook's inline plots) nor opens a window."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def write_figure(path: Path, fig) -> None:
    """Save a matplotlib figure as PNG, atomically."""
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    write_atomic(path, buf.getvalue())


