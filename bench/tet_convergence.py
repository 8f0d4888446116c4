"""DOF and wall time each mesh kind needs for a 1 % answer: the stroke at T_end of the validation
coil (or a shorter coil of the same geometry, `--turns`) on a family of swept meshes and a family
of 10-node tetrahedral meshes (`mesh.kind = "tet"`, the paper's C3D10), both against the stroke
Richardson-extrapolated from the swept family (docs/verification.md, "Mesh convergence").

The coil is elastic and path independent, so the heating runs in 20 °C increments; contact is
off (the validation coil under its load does not close). Every run is on the same machine, one
after another; the core count is printed.

    python bench/tet_convergence.py [--turns 1] [--swept JSON] [--tet JSON]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from tcpa.config import Config, Contact, Geometry, Loading, Mesh
from tcpa.simulation import run

sys.path.insert(0, str(Path(__file__).parent))
from mesh_convergence import observed_order  # noqa: E402

# [around, per_annulus, per_turn]: the swept family h ∝ 1/k (around 4k, per_turn 8k) and tets
# refined around and along together, then along only (tets are long along the fiber).
SWEPT = [[8, 1, 16], [12, 1, 24], [16, 1, 32]]  # h ∝ 1 / per_turn, the order from these three
TET = [[8, 1, 8], [8, 1, 16], [12, 1, 16], [12, 1, 24]]


def stroke(kind: str, around: int, per_annulus: int, per_turn: int, turns: float,
           T_step: float) -> tuple[float, int, float]:
    """(stroke % at T_end, DOF, wall s) of one run."""
    cfg = Config(geometry=dataclasses.replace(Geometry(), turns=turns),
                 mesh=Mesh(kind=kind, around=around, per_annulus=per_annulus, per_turn=per_turn),
                 loading=dataclasses.replace(Loading(), temperature_step=T_step, load_increments=2),
                 contact=dataclasses.replace(Contact(), enabled=False))
    cfg = dataclasses.replace(cfg, output=dataclasses.replace(cfg.output, xdmf=False, plot=False))
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        res = run(cfg, d, progress=False)
        wall = time.perf_counter() - t
    return res.summary["final"]["stroke_percent"], res.summary["mesh"]["dof"], wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--turns", type=float, default=1.0)
    ap.add_argument("--T-step", type=float, default=20.0)
    ap.add_argument("--swept", default=None, help="JSON list of [around, per_annulus, per_turn]")
    ap.add_argument("--tet", default=None, help="JSON list of [around, per_annulus, per_turn]")
    args = ap.parse_args()
    swept = json.loads(args.swept) if args.swept else SWEPT
    tet = json.loads(args.tet) if args.tet else TET
    print(f"cores: {os.cpu_count()}; coil of {args.turns:g} turns, heating in {args.T_step:g} °C steps")
    print(f"{'kind':>5} {'around':>6} {'per_ann':>7} {'per_turn':>8} {'DOF':>8} {'stroke%':>10} {'wall s':>8}")
    rows = []
    for kind, meshes in (("swept", swept), ("tet", tet)):
        for around, per_ann, per_turn in meshes:
            s, dof, wall = stroke(kind, around, per_ann, per_turn, args.turns, args.T_step)
            print(f"{kind:>5} {around:6d} {per_ann:7d} {per_turn:8d} {dof:8d} {s:10.4f} {wall:8.1f}",
                  flush=True)
            rows.append((kind, around, per_ann, per_turn, dof, s, wall))
    fam = [r for r in rows if r[0] == "swept"][-3:]
    p, s_inf = observed_order([1.0 / r[3] for r in fam], [r[5] for r in fam])
    print(f"swept family: observed order {p:.2f}, extrapolated stroke {s_inf:.4f} %")
    for kind in ("swept", "tet"):
        ok = None
        for r in rows:
            if r[0] != kind:
                continue
            err = 100 * (r[5] / s_inf - 1)
            print(f"  {kind:>5} {r[1]:3d}/{r[2]}/{r[3]:3d}: {r[4]:8d} DOF  {err:+7.3f} %  {r[6]:7.1f} s")
            if abs(err) <= 1.0 and (ok is None or r[4] < ok[4]):
                ok = r
        if ok is None:
            print(f"  {kind}: no measured mesh within 1 %")
        else:
            print(f"  {kind}: cheapest within 1 %: around {ok[1]}, per_annulus {ok[2]}, per_turn {ok[3]}: "
                  f"{ok[4]} DOF, {ok[6]:.1f} s")


if __name__ == "__main__":
    main()
