"""The helical-periodic cell of the default coil (the validation coil's section, 23 → 122 °C in
the default increments), warm: the whole stroke–temperature curve's wall time, DOF and Newton
iterations, with its contact against its images on (the default) and off, next to the full
5-turn coil's.

    python bench/periodic.py [--repeat R] [--full]
"""

from __future__ import annotations

import argparse
import os
import time

import tcpa


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="timed warm runs of the cell (best kept)")
    ap.add_argument("--full", action="store_true", help="also run the full 5-turn coil once")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}")
    for contact in (True, False):
        cfg = tcpa.Config.default().replace(**{"model.kind": "periodic", "contact.enabled": contact,
                                               "output.xdmf": False})
        tcpa.simulate(cfg, keep_fields=False)  # warm: kernels compiled and loaded
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = tcpa.simulate(cfg, keep_fields=False)
            wall = time.perf_counter() - t0
            best = wall if best is None else min(best, wall)
        s = res.summary
        print(f"cell ({cfg.periodic.angle:g}°, {s['mesh']['layers']} layer, contact "
              f"{'on' if contact else 'off'}): {s['mesh']['dof']} DOF, wall {best:.3f} s (best of "
              f"{args.repeat}), Newton iterations {s['timings_s']['newton_iterations']}, "
              f"factorisations {s['timings_s']['factorizations']}, stroke at {cfg.loading.T_end:g} °C "
              f"{res.final('stroke_percent'):.4f} %")
    if args.full:
        full = tcpa.Config.default().replace(**{"output.xdmf": False})
        t0 = time.perf_counter()
        r = tcpa.simulate(full, keep_fields=False)
        wall = time.perf_counter() - t0
        t = r.summary["timings_s"]
        print(f"full 5-turn coil: {r.summary['mesh']['dof']} DOF, wall {wall:.1f} s, Newton iterations "
              f"{t['newton_iterations']}, factorisations {t['factorizations']}, stroke "
              f"{r.final('stroke_percent'):.4f} %")


if __name__ == "__main__":
    main()
