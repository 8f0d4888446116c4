"""Mesh convergence of the validation stroke at T_end: runs the default case at several swept-mesh
resolutions and prints stroke, DOF and wall time per mesh, the observed order and the
Richardson-extrapolated stroke.

The heating step uses large increments here (the model is elastic and path independent, so the
end state does not depend on them; the default config's 5 °C increments are for the curve).

    python bench/mesh_convergence.py [--meshes JSON] [--hex27] [--reference STROKE]

--hex27 runs the 27-node hexahedra (full integration, the only stable rule for them) at the
family's sizes instead; --reference gives the extrapolated stroke to measure them against (the
hex20 family's, docs/verification.md) when the run has no family of its own.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import tempfile
import time

from tcpa.config import Config, Loading, Mesh
from tcpa.simulation import run

# A family refined uniformly around and along the fiber (h ∝ 1/k: around = 4k, per_turn = 8k,
# one element per annulus, whose 0.1 mm width quadratic elements resolve), then checks of the
# radial resolution and of full integration.
FAMILY = [(8, 1, 16, "reduced"), (12, 1, 24, "reduced"), (16, 1, 32, "reduced"),
          (20, 1, 40, "reduced")]  # k = 2, 3, 4, 5
CHECKS = [(8, 2, 16, "reduced"), (8, 1, 8, "reduced"), (8, 1, 16, "full")]
MESHES = FAMILY + CHECKS
HEX27 = [(8, 1, 8, "full", "hex27"), (8, 1, 16, "full", "hex27"), (12, 1, 24, "full", "hex27"),
         (8, 2, 16, "full", "hex27")]


def observed_order(h: list[float], s: list[float]) -> tuple[float, float]:
    """Order p and extrapolated value from three (h, s) pairs, s = s∞ + c h^p (any ratios)."""
    target = (s[0] - s[1]) / (s[1] - s[2])
    f = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - target  # noqa: E731
    lo, hi = 0.1, 12.0
    if f(lo) * f(hi) > 0:
        return math.nan, math.nan
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
    p = 0.5 * (lo + hi)
    return p, s[2] + (s[2] - s[1]) / ((h[1] / h[2]) ** p - 1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--meshes", default=None,
                    help="JSON list of [around, per_annulus, per_turn, integration(, element)]")
    ap.add_argument("--hex27", action="store_true", help="the 27-node meshes (HEX27) instead")
    ap.add_argument("--reference", type=float, default=None,
                    help="extrapolated stroke (%%) to report errors against")
    ap.add_argument("--T-step", type=float, default=20.0)
    args = ap.parse_args()
    meshes = json.loads(args.meshes) if args.meshes else (HEX27 if args.hex27 else MESHES)
    meshes = [tuple(m) + ("hex20",) * (5 - len(m)) for m in meshes]
    print(f"cores: {os.cpu_count()}")
    print(f"{'around':>6} {'per_ann':>7} {'per_turn':>8} {'integr':>8} {'element':>7} {'DOF':>8} "
          f"{'stroke%':>10} {'wall s':>8}")
    results = []
    for around, per_ann, per_turn, integ, element in meshes:
        cfg = Config(mesh=Mesh(around=around, per_annulus=per_ann, per_turn=per_turn, integration=integ,
                               element=element),
                     loading=dataclasses.replace(Loading(), temperature_step=args.T_step, load_increments=2))
        cfg = dataclasses.replace(cfg, output=dataclasses.replace(cfg.output, xdmf=False, plot=False))
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            res = run(cfg, d, progress=False)
            wall = time.perf_counter() - t
        s = res.summary
        print(f"{around:6d} {per_ann:7d} {per_turn:8d} {integ:>8} {element:>7} {s['mesh']['dof']:8d} "
              f"{s['final']['stroke_percent']:10.4f} {wall:8.1f}", flush=True)
        results.append((around, per_turn, integ, s["final"]["stroke_percent"], s["mesh"]["dof"], wall,
                        element, per_ann))
    fam = [r for r in results if (r[0], r[1], r[2], r[6], r[7]) in {m + ("hex20",) for m in FAMILY}]
    s_inf = math.nan if args.reference is None else args.reference
    for k in range(len(fam) - 2):  # the order from every three consecutive sizes
        tri = fam[k:k + 3]
        p, s_inf = observed_order([4.0 / m[0] for m in tri], [m[3] for m in tri])
        print(f"sizes k = {tri[0][0] // 4}..{tri[2][0] // 4}: observed order p = {p:.2f}; "
              f"extrapolated stroke {s_inf:.4f} %")
    if len(fam) >= 3 or args.reference is not None:
        for m in results:
            print(f"  {m[6]} around {m[0]:3d} per_annulus {m[7]} per_turn {m[1]:3d} {m[2]:>8}: "
                  f"{100 * (m[3] / s_inf - 1):+.3f} % from the extrapolated value")

    if len(fam) >= 2:  # wall time ∝ DOF^b over the family
        import numpy as np

        b, _ = np.polyfit(np.log([m[4] for m in fam]), np.log([m[5] for m in fam]), 1)
        print(f"wall time vs DOF over the family: exponent b = {b:.2f} (wall ∝ DOF^b)")


if __name__ == "__main__":
    main()
