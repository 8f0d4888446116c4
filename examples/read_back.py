"""Save a result and read it back.

`tcpa.simulate` keeps everything in memory; `Result.save(folder)` writes the folder `tcpa run`
writes (curve.csv, summary.json, config.resolved.toml, fields.xdmf + fields.h5, stroke.png,
checkpoint.npz) and `tcpa.load(folder)` reads it back. This script checks that the curve read
back equals the one computed (curve.csv keeps 10 significant digits) and reads the final
displacement field as a meshio mesh.

    python examples/read_back.py [OUTPUT_FOLDER]

The result folder `read_back_result/` (with its stroke.png) goes into OUTPUT_FOLDER (default:
next to this script).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

import tcpa

#: Coarse settings that run in a few seconds: for tests and quick looks.
COARSE = {"geometry.turns": 0.5, "mesh.per_turn": 8, "loading.T_end": 60.0,
          "loading.temperature_step": 20.0, "loading.load_increments": 1}

#: relative tolerance of "equal" for the curve read back: curve.csv holds 10 significant digits.
CSV_RTOL = 1e-9


def max_displacement(mesh) -> float:
    """mm, the largest nodal displacement magnitude of a meshio mesh's 'displacement'."""
    return float(np.linalg.norm(mesh.point_data["displacement"], axis=1).max())


def main(coarse: bool = False, out_dir: str | Path | None = None) -> dict:
    """Run a case, save it, load it back and compare.

    Args:
        coarse: run the coarse, seconds-long version (`COARSE`).
        out_dir: folder in which to write `read_back_result/`; None uses a temporary folder
            that is removed afterwards.

    Returns:
        dict: curves_equal (bool), increments (curve rows), field_increments (meshes read
        back), stroke_at_T_end (%), max_displacement (mm, final fields read back) and
        max_displacement_in_memory (mm, the same from the run's own fields), files (names
        in the result folder).
    """
    cfg = tcpa.Config.default()
    if coarse:
        cfg = cfg.replace(**COARSE)
    res = tcpa.simulate(cfg)

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(out_dir if out_dir is not None else tmp) / "read_back_result"
        res.save(folder)
        loaded = tcpa.load(folder)

        # The curve read back equals the computed one to curve.csv's 10 digits.
        try:
            pd.testing.assert_frame_equal(res.curve, loaded.curve, rtol=CSV_RTOL, atol=0.0)
            curves_equal = True
        except AssertionError:
            curves_equal = False

        # The fields: one meshio mesh per increment, read from fields.h5; the last one here.
        meshes = loaded.fields()
        final = loaded.fields(final=True)
        numbers = {"curves_equal": curves_equal,
                   "increments": len(loaded.curve),
                   "field_increments": len(meshes),
                   "stroke_at_T_end": loaded.final("stroke_percent"),
                   "max_displacement": max_displacement(final),
                   "max_displacement_in_memory": max_displacement(res.fields(final=True)),
                   "files": sorted(p.name for p in folder.iterdir())}
    return numbers


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    numbers = main(out_dir=out)
    print(f"curves equal after save/load: {numbers['curves_equal']} ({numbers['increments']} increments)")
    print(f"stroke at T_end: {numbers['stroke_at_T_end']:.6f} %")
    print(f"max displacement (final fields read back): {numbers['max_displacement']:.6f} mm")
    print(f"result folder: {out / 'read_back_result'} ({', '.join(numbers['files'])})")
