"""Design maps and design search (docs/maps.md): a grid of designs over twist, coil geometry,
load and chirality, each run on the helical-periodic cell (or the full coil) in parallel on
Dask, with its stroke, touch temperature, blocked force and stress, work, specific work and
passive stiffness; heat maps, Pareto fronts and a report; and a derivative-free search for the
best design under constraints, checked as a full finite coil.

    spec      map files: axes, design variables, measures (load_map, MapSpec)
    measures  one design's measures, where it runs (evaluate_design)
    run       designs on Dask, cached in designs.jsonl and resumable (evaluate_designs)
    report    map.csv, heat maps, Pareto fronts, report.md
    search    tcpa optimize: differential evolution on the cell, the optimum as a full coil
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from .spec import DERIVED, MAPS, MEASURES, Axis, Design, MapSpec, load_map, map_text

if TYPE_CHECKING:
    import pandas

__all__ = ["DERIVED", "MAPS", "MEASURES", "Axis", "Design", "MapResult", "MapSpec", "design_map",
           "load_map", "map_text", "run_map"]


@dataclass(frozen=True)
class MapResult:
    """What `tcpa.design_map` returns: map.csv's table (one row per design: axis values,
    measures, status, wall time) and where the outputs are."""

    name: str
    table: "pandas.DataFrame"
    folder: Path
    wall_s: float


def run_map(spec: MapSpec, out_dir: str | Path, workers: int | None = None, scheduler: str | None = None,
            log: Callable[[str], None] = print, connect_timeout: float = 30.0, retries: int = 1,
            jobqueue=None) -> MapResult:
    """Run every design of spec (in parallel; cached ones reused), then write map.csv, the heat
    maps, the Pareto fronts and report.md into out_dir/<map name>/. The cluster: local workers,
    an existing scheduler, or a batch queue (jobqueue: tcpa.studies.JobQueue)."""
    from ..results import write_atomic
    from ..results.progress import StudyProgress
    from ..studies import connect_cluster
    from .report import map_table, write_map_outputs
    from .run import DesignCache, design_keys, evaluate_designs

    t0 = time.perf_counter()
    designs = spec.designs()
    possible = [d for d in designs if d.doc is not None]
    client, cluster, threads = connect_cluster(max(1, len(possible)), workers, scheduler, connect_timeout,
                                               jobqueue)
    root = Path(out_dir) / spec.name
    bar = log if isinstance(log, StudyProgress) else StudyProgress(live=False, write=log, label="tcpa map")
    try:
        root.mkdir(parents=True, exist_ok=True)
        write_atomic(root / "map.toml", spec.text)
        cache = DesignCache(root / "designs.jsonl")
        keys = design_keys(spec, designs)
        bar(f"tcpa map {spec.name}: {len(designs)} designs ({len(designs) - len(possible)} impossible, "
            f"{sum(1 for k in keys.values() if k in cache.entries)} cached) on "
            f"{len(client.scheduler_info()['workers'])} workers")
        bar.begin(len(possible))
        bar.submitted(len(possible))

        def on_result(d: Design, res: dict, ran: bool) -> None:
            if res["status"] == "impossible":
                return
            bar.finished({"cached": "reused"}.get(res["status"], res["status"]), True)
            if res["status"] == "failed":
                bar(f"  design {d.index} {d.values}: failed — {res.get('error', '')}")

        results = evaluate_designs(spec, designs, cache, client, threads, on_result, retries, keys)
    finally:
        bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - t0
    write_map_outputs(spec, designs, results, root, wall)
    bar(f"tcpa map {spec.name}: done in {wall:.1f} s; {root}/map.csv, report.md, heat maps, Pareto fronts")
    return MapResult(spec.name, map_table(spec, designs, results), root, wall)


def design_map(name_or_file: str, out_dir: str | Path = "maps", *, workers: int | None = None,
               scheduler: str | None = None, progress: bool = False) -> MapResult:
    """Run a shipped map (by name: twist-index, pitch) or a map file, its designs in parallel on
    Dask, into out_dir/<map name>/; return map.csv's table.

    Example:
        >>> res = tcpa.design_map("twist-index", "maps")  # doctest: +SKIP
        >>> res.table.sort_values("specific_work").tail(3)  # doctest: +SKIP
    """
    log = (lambda m: print(m, file=sys.stderr, flush=True)) if progress else (lambda m: None)
    return run_map(load_map(name_or_file), out_dir, workers, scheduler, log)
