"""Homochiral against heterochiral: the same coil with the fiber's twist in the coil's hand or
against it.

The paper's point is that chirality decides the sign of actuation: a homochiral coil (fiber
twist and coil of the same handedness) contracts on heating, a heterochiral one contracts far
less or extends. This script runs both versions of the validation coil, draws both
stroke–temperature curves on one plot and prints the stroke of each at the final temperature.

    python examples/chirality.py [OUTPUT_FOLDER]

The figure `chirality.png` goes into OUTPUT_FOLDER (default: next to this script).
"""

from __future__ import annotations

import sys
from pathlib import Path

from matplotlib.figure import Figure

import tcpa

#: Coarse settings that run in a few seconds per case: for tests and quick looks.
COARSE = {"geometry.turns": 0.5, "mesh.per_turn": 8, "loading.T_end": 60.0,
          "loading.temperature_step": 20.0, "loading.load_increments": 1}

CHIRALITIES = ("homochiral", "heterochiral")


def main(coarse: bool = False, out_dir: str | Path | None = None) -> dict:
    """Run the coil homochiral and heterochiral and return the stroke of each at T_end.

    Args:
        coarse: run the coarse, seconds-long version (`COARSE`).
        out_dir: folder to save `chirality.png` in; None draws no figure.

    Returns:
        dict: T_end (°C) and, per chirality, the stroke at T_end (% contraction of the loaded
        length; negative = extension), plus `curves` (chirality -> curve DataFrame).
    """
    base = tcpa.Config.default()
    if coarse:
        base = base.replace(**COARSE)

    # Only the chirality changes between the two runs; replace() returns a new validated config.
    results = {c: tcpa.simulate(base.replace(**{"twist.chirality": c})) for c in CHIRALITIES}

    if out_dir is not None:
        fig = Figure(figsize=(5.5, 4), layout="tight")
        ax = fig.add_subplot()
        for chirality, res in results.items():
            # From the last load increment (T0, zero stroke) through the heating step.
            start = res.curve.index[res.curve["step"] == 1][-1]
            heat = res.curve.loc[start:]
            ax.plot(heat["temperature"], heat["stroke_percent"], "o-", ms=3, label=chirality)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("temperature (°C)")
        ax.set_ylabel("stroke (% contraction of the loaded length)")
        ax.set_title("chirality" + (" (coarse)" if coarse else ""))
        ax.legend()
        ax.grid(alpha=0.3)
        fig.savefig(Path(out_dir) / "chirality.png", dpi=120)

    out: dict = {"T_end": base.loading.T_end}
    out.update({c: res.final("stroke_percent") for c, res in results.items()})
    out["curves"] = {c: res.curve for c, res in results.items()}
    return out


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    numbers = main(out_dir=out)
    for c in CHIRALITIES:
        print(f"{c:>12}: stroke at {numbers['T_end']:g} °C = {numbers[c]:.6f} %")
    print(f"figure: {out / 'chirality.png'}")
