"""The paper's nylon (`material.preset = "nylon66"`) against Choy's measured nylon 6,6
(`"choy1984"`), side by side: the validation coil (full 5-turn model) and an infinitely long coil of
its section (the periodic cell): free stroke and stroke at 0.1 N at 122 °C, the blocked force
held at its unloaded length (0 % prestrain), and the axial stiffness unloaded at 23 °C and at the
free coil's heated state at 122 °C (the tangent there).

    python bench/materials.py [--cell-only]
"""

from __future__ import annotations

import argparse
import os
import time

import tcpa
from tcpa.maps.measures import axial_stiffness


def row(kind: str, preset: str) -> dict:
    base = tcpa.Config.default().replace(**{"model.kind": kind, "material.preset": preset, "output.xdmf": False})
    t0 = time.perf_counter()
    free = tcpa.simulate(base.replace(**{"loading.load": 0.0}), keep_fields=False)
    loaded = tcpa.simulate(base, keep_fields=False)
    held = tcpa.simulate(base.replace(**{"loading.mode": "isometric", "loading.load": 0.0}), keep_fields=False)
    perf = held.summary["performance"]
    model = free.model
    return {"model": kind, "preset": preset, "free_stroke_%": free.final("stroke_percent"),
            "stroke_0.1N_%": loaded.final("stroke_percent"), "blocked_peak_N": perf["peak_blocked_force_N"],
            "force_at_122C_N": perf["force_at_T_end_N"], "stiffness_23C_N_per_mm": axial_stiffness(model, 23.0),
            "stiffness_122C_N_per_mm": axial_stiffness(model, 122.0, free.state), "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cell-only", action="store_true")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}")
    kinds = ("periodic",) if args.cell_only else ("periodic", "coil")
    rows = [row(k, p) for k in kinds for p in ("nylon66", "choy1984")]
    keys = list(rows[0])
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in keys))


if __name__ == "__main__":
    main()
