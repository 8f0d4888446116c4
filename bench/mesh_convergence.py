"""Mesh convergence of the validation stroke at T_end: runs the default case at several swept-mesh
resolutions and prints stroke, DOF and wall time per mesh, the observed order and the
Richardson-extrapolated stroke.

The heating step uses large increments here (the model is elastic and path independent, so the
end state does not depend on them; the default config's 5 °C increments are for the curve).

    python bench/mesh_convergence.py [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import tempfile
import time

from tcpa.config import Config, Loading, Mesh
from tcpa.runner import run

MESHES = [  # (around, per_annulus, per_turn, integration)
    (8, 1, 8, "full"),
    (8, 1, 8, "reduced"),
    (8, 1, 16, "reduced"),
    (12, 1, 12, "reduced"),
    (12, 1, 16, "reduced"),
    (12, 1, 16, "full"),
    (16, 1, 24, "reduced"),
    (16, 2, 32, "reduced"),
]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--meshes", default=None, help="JSON list of [around, per_annulus, per_turn, integration]")
    ap.add_argument("--T-step", type=float, default=20.0)
    args = ap.parse_args()
    meshes = json.loads(args.meshes) if args.meshes else MESHES
    print(f"cores: {os.cpu_count()}")
    print(f"{'around':>6} {'per_ann':>7} {'per_turn':>8} {'integr':>8} {'DOF':>8} {'stroke%':>10} {'wall s':>8}")
    for around, per_ann, per_turn, integ in meshes:
        cfg = Config(mesh=Mesh(around=around, per_annulus=per_ann, per_turn=per_turn, integration=integ),
                     loading=dataclasses.replace(Loading(), temperature_step=args.T_step, load_increments=2))
        cfg = dataclasses.replace(cfg, output=dataclasses.replace(cfg.output, xdmf=False, plot=False))
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            res = run(cfg, d, progress=False)
            wall = time.perf_counter() - t
        s = res.summary
        print(f"{around:6d} {per_ann:7d} {per_turn:8d} {integ:>8} {s['mesh']['dof']:8d} "
              f"{s['final']['stroke_percent']:10.4f} {wall:8.1f}", flush=True)


if __name__ == "__main__":
    main()
