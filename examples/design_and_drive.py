"""Design a muscle on the helical-periodic cell, then drive the best design electrically.

A small design map (surface bias angle × spring index at 0.1 N; every design an infinitely long
coil's interior, about a second each) picks the design with the most specific work; that design
is then heated by a square-wave current in still air (`tcpa.drive`), giving its time constant and
the stroke it follows at the drive's frequency.

    python examples/design_and_drive.py [OUTPUT_FOLDER]
"""

from __future__ import annotations

import sys
from pathlib import Path

import tcpa

MAP = """
[map]
name = "design"
measures = ["stroke_percent", "specific_work", "blocked_stress"]
[base]
model = {{ kind = "periodic" }}
twist = {{ chirality = "homochiral" }}
loading = {{ load = 0.1, T_end = {T_end}, temperature_step = {step} }}
[axes]
"twist.surface_angle" = {angles}
spring_index = {indices}
"""


def main(coarse: bool = False, out_dir: str | Path | None = None) -> dict:
    out = Path(out_dir) if out_dir is not None else Path(__file__).with_suffix("")
    out.mkdir(parents=True, exist_ok=True)
    # the grid: coarse for the tests, a few designs otherwise
    angles, indices = ([40.0, 60.0], [4.0]) if coarse else ([30.0, 45.0, 60.0], [3.0, 4.5, 6.0])
    T_end, step = (80.0, 20.0) if coarse else (122.0, 5.0)
    path = out / "design.toml"
    path.write_text(MAP.format(T_end=T_end, step=step, angles=angles, indices=indices))
    res = tcpa.design_map(str(path), out, workers=1)  # map.csv, heat maps, report.md in out/design/
    best = res.table.loc[res.table["specific_work"].idxmax()]
    print(res.table[["twist.surface_angle", "spring_index", "stroke_percent", "specific_work"]].to_string(index=False))
    # drive the best design: a square-wave current through a 10 Ω heater, natural convection
    cfg = tcpa.Config.default().replace(**{
        "model.kind": "periodic", "twist.chirality": "homochiral",
        "twist.surface_angle": float(best["twist.surface_angle"]),
        "geometry.coil_diameter": float(best["spring_index"]) * 1.0, "loading.load": 0.1,
        "loading.T_end": T_end, "loading.temperature_step": step,
        "drive.source": "current", "drive.amplitude": 0.12, "drive.waveform": "square",
        "drive.frequency": 0.01, "drive.duration": 200.0, "output.xdmf": False})
    drv = tcpa.drive(cfg)
    drv.table.to_csv(out / "drive.csv", index=False)
    s = drv.summary
    print(f"best: α_f = {best['twist.surface_angle']:g}°, spring index {best['spring_index']:g}: "
          f"{best['specific_work']:.4g} J/kg; driven at 0.12 A, 0.01 Hz: τ = {s['time_constant_s']:.3g} s, "
          f"up to {s['T_max_C']:.4g} °C, stroke amplitude {s['stroke_amplitude_percent']:.4g} %")
    return {"best_angle": float(best["twist.surface_angle"]), "best_index": float(best["spring_index"]),
            "specific_work": float(best["specific_work"]), "time_constant": s["time_constant_s"],
            "T_max": s["T_max_C"], "stroke_amplitude": s["stroke_amplitude_percent"]}


if __name__ == "__main__":
    main(out_dir=sys.argv[1] if len(sys.argv) > 1 else None)
