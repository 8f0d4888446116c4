"""The paper's validation coil: stroke against temperature.

The built-in default config *is* the validation coil (D = 4.35 mm, d = 1 mm, p = 4.57 mm, 5
turns, surface twist 31°, homochiral, 0.1 N load, heated from 23 °C to 122 °C in 5 °C steps).
This script runs it in memory with `tcpa.simulate`, plots the stroke–temperature curve and
reports the stroke at the final temperature.

Run it from the repository root (about a minute):

    python examples/validation_curve.py [OUTPUT_FOLDER]

The figure `validation_curve.png` goes into OUTPUT_FOLDER (default: next to this script).
"""

from __future__ import annotations

import sys
from pathlib import Path

from matplotlib.figure import Figure

import tcpa

#: A coarse version of the same coil that runs in a few seconds (half a turn, one load
#: increment, heated to 60 °C in 20 °C steps): for tests and quick looks, not for physics.
COARSE = {"geometry.turns": 0.5, "mesh.per_turn": 8, "loading.T_end": 60.0,
          "loading.temperature_step": 20.0, "loading.load_increments": 1}


def heating_curve(curve):
    """The rows of a curve from the end of the load step on (the last load increment, at T0
    with zero stroke, then each heating increment): what a stroke–temperature plot shows."""
    start = curve.index[curve["step"] == 1][-1]
    return curve.loc[start:]


def main(coarse: bool = False, out_dir: str | Path | None = None) -> dict:
    """Run the validation coil and return its key numbers.

    Args:
        coarse: run the coarse, seconds-long version (`COARSE`) instead of the full coil.
        out_dir: folder to save `validation_curve.png` in; None draws no figure.

    Returns:
        dict with T_end (°C), stroke_at_T_end (% contraction of the loaded length, positive =
        contraction), peak_stroke (%), increments (curve rows) and the curve (DataFrame).
    """
    cfg = tcpa.Config.default()
    if coarse:
        cfg = cfg.replace(**COARSE)

    res = tcpa.simulate(cfg)  # in memory: nothing is written to disk

    if out_dir is not None:
        # The object-oriented matplotlib API: a Figure renders its PNG with the Agg canvas
        # without touching pyplot's global state or backend.
        fig = Figure(figsize=(5.5, 4), layout="tight")
        ax = fig.add_subplot()
        heat = heating_curve(res.curve)
        ax.plot(heat["temperature"], heat["stroke_percent"], "o-", ms=3)
        ax.set_xlabel("temperature (°C)")
        ax.set_ylabel("stroke (% contraction of the loaded length)")
        ax.set_title("validation coil" + (" (coarse)" if coarse else ""))
        ax.grid(alpha=0.3)
        fig.savefig(Path(out_dir) / "validation_curve.png", dpi=120)

    return {"T_end": cfg.loading.T_end,
            "stroke_at_T_end": res.final("stroke_percent"),
            "peak_stroke": res.summary["peak_stroke_percent"],
            "increments": len(res.curve),
            "curve": res.curve}


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    numbers = main(out_dir=out)
    print(f"stroke at {numbers['T_end']:g} °C: {numbers['stroke_at_T_end']:.6f} % "
          f"(peak {numbers['peak_stroke']:.6f} %, {numbers['increments']} increments)")
    print(f"figure: {out / 'validation_curve.png'}")
