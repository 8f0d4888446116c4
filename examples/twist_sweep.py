"""A twist-angle sweep: the stroke at the final temperature against the fiber's surface twist.

A study is just a loop: each case is the base config with one value replaced
(`cfg.replace(**{"twist.surface_angle": angle})`), run in memory with `tcpa.simulate`. The
results are gathered in a pandas DataFrame and plotted. (For the paper's studies run in
parallel and written to disk, see `tcpa.study("twist", ...)`.)

    python examples/twist_sweep.py [OUTPUT_FOLDER]

The figure `twist_sweep.png` goes into OUTPUT_FOLDER (default: next to this script).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

import tcpa

#: Coarse settings that run in a few seconds per case: for tests and quick looks.
COARSE = {"geometry.turns": 0.5, "mesh.per_turn": 8, "loading.T_end": 60.0,
          "loading.temperature_step": 20.0, "loading.load_increments": 1}

#: degrees, the surface twist angles α_f of the sweep (the validation coil has 31°).
SURFACE_ANGLES = (0.0, 15.0, 30.0, 42.0)


def main(coarse: bool = False, out_dir: str | Path | None = None) -> dict:
    """Sweep the surface twist angle and return the table.

    Args:
        coarse: run the coarse, seconds-long version (`COARSE`) of each case.
        out_dir: folder to save `twist_sweep.png` in; None draws no figure.

    Returns:
        dict: T_end (°C) and `table`, a DataFrame with one row per angle: surface_angle
        (degrees), stroke_percent at T_end (%), peak_stroke_percent (%, the largest
        contraction of the heating step) and increments (curve rows).
    """
    base = tcpa.Config.default()
    if coarse:
        base = base.replace(**COARSE)

    rows = []
    for angle in SURFACE_ANGLES:
        res = tcpa.simulate(base.replace(**{"twist.surface_angle": angle}))
        rows.append({"surface_angle": angle,
                     "stroke_percent": res.final("stroke_percent"),
                     "peak_stroke_percent": res.summary["peak_stroke_percent"],
                     "increments": len(res.curve)})
    table = pd.DataFrame(rows)

    if out_dir is not None:
        fig = Figure(figsize=(5.5, 4), layout="tight")
        ax = fig.add_subplot()
        ax.plot(table["surface_angle"], table["stroke_percent"], "o-")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("surface twist angle α_f (degrees)")
        ax.set_ylabel(f"stroke at {base.loading.T_end:g} °C (%)")
        ax.set_title("twist sweep" + (" (coarse)" if coarse else ""))
        ax.grid(alpha=0.3)
        fig.savefig(Path(out_dir) / "twist_sweep.png", dpi=120)

    return {"T_end": base.loading.T_end, "table": table}


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    numbers = main(out_dir=out)
    print(numbers["table"].to_string(index=False))
    print(f"figure: {out / 'twist_sweep.png'}")
