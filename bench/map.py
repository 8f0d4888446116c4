"""A design map of at least 1 000 periodic-cell designs on this machine's cores: designs per
second, the wall time per design on a worker, and the cached re-run's time.

    python bench/map.py [--num-angle 21] [--num-index 25] [--out DIR]

The grid is the shipped twist-index map's (homochiral, 23 -> 122 °C in the default increments,
free and at 0.1 N, every measure) on a finer grid: 21 surface angles × 25 spring indices × 2
loads = 1 050 designs by default.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import tempfile
import time

import numpy as np

from tcpa.maps import Axis, load_map, run_map


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--num-angle", type=int, default=21)
    ap.add_argument("--num-index", type=int, default=25)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=None, help="output folder (default: a temporary one, removed)")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}")
    shipped = load_map("twist-index")
    axes = (Axis("twist.surface_angle", tuple(np.linspace(0.0, 80.0, args.num_angle))),
            Axis("spring_index", tuple(np.linspace(2.0, 8.0, args.num_index))),
            Axis("loading.load", (0.0, 0.1)))
    spec = dataclasses.replace(shipped, name="twist-index-fine", axes=axes,
                               fixed={a.name: a.values[-1] if a.name == "loading.load" else a.values[0] for a in axes})
    out = args.out or tempfile.mkdtemp(prefix="tcpa-bench-map-")
    try:
        t0 = time.perf_counter()
        res = run_map(spec, out, workers=args.workers, log=lambda m: None)
        wall = time.perf_counter() - t0
        t = res.table
        ran = t[t["status"] == "done"]
        print(f"map of {len(t)} designs ({(t['status'] == 'done').sum()} done, {(t['status'] == 'failed').sum()} "
              f"failed, {(t['status'] == 'impossible').sum()} impossible): wall {wall:.1f} s, "
              f"{len(t) / wall:.2f} designs per second, per design on a worker {ran['wall_s'].mean():.3f} s "
              f"(median {ran['wall_s'].median():.3f}, max {ran['wall_s'].max():.2f})")
        t0 = time.perf_counter()
        again = run_map(spec, out, workers=args.workers, log=lambda m: None)
        print(f"cached re-run: {time.perf_counter() - t0:.1f} s ({(again.table['status'] == 'cached').sum()} cached)")
    finally:
        if args.out is None:
            shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
