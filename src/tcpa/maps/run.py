"""Running a map's designs in parallel on Dask, cached and resumable (docs/maps.md,
"Execution").

Each design is keyed by its resolved config, its measures and temperatures and the code version
(`design_key`). The client's `designs.jsonl` in the output folder is the cache: one line per
finished design, appended as its result comes back, so that an interrupted map resumes with
only its missing designs and a finished design is never computed again. Designs run on the
workers (`tcpa.maps.measures.evaluate_design`), which need not share the client's disk: only
the config document goes out and the measures come back. A worker killed in the middle of a
map costs only the designs it was running: Dask reschedules them on the others.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path
from typing import Callable

from ..config import config_from_dict, resolve
from .measures import evaluate_design
from .spec import Design, MapSpec

__all__ = ["DesignCache", "design_key", "design_keys", "evaluate_designs"]


def design_key(doc: dict, measures, temperatures) -> str:
    """The identity of a design's result: its resolved config's hash, the measures and
    temperatures asked for."""
    from ..simulation import config_hash

    h = hashlib.sha256(config_hash(resolve(config_from_dict(doc))).encode())
    h.update(json.dumps([sorted(measures), sorted(temperatures)]).encode())
    return h.hexdigest()[:20]


def design_keys(spec: MapSpec, designs: list[Design]) -> dict[int, str]:
    """Each possible design's key (design_key), by index."""
    return {d.index: design_key(d.doc, spec.measures, spec.temperatures) for d in designs if d.doc is not None}


class DesignCache:
    """designs.jsonl: {key, status, measures, wall_s, error?} per line, appended and flushed as
    results come in (a torn last line, from a kill mid-write, is ignored)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.entries: dict[str, dict] = {}
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                try:
                    e = json.loads(line)
                except ValueError:
                    continue
                if isinstance(e, dict) and e.get("status") == "done" and "key" in e:
                    self.entries[e["key"]] = e

    def add(self, key: str, result: dict) -> None:
        entry = {"key": key, **result}
        if result.get("status") == "done":
            self.entries[key] = entry
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as f:
            f.write(json.dumps(entry, allow_nan=True) + "\n")
            f.flush()


def evaluate_designs(spec: MapSpec, designs: list[Design], cache: DesignCache, client, threads: int,
                     on_result: Callable[[Design, dict, bool], None] | None = None,
                     retries: int = 1, keys: dict[int, str] | None = None) -> dict[int, dict]:
    """Each design's result by index: impossible ones reported, cached ones reused, the rest run
    on the client's cluster (the same resolved design run once). on_result(design, result, ran)
    is called as each comes in; keys: the designs' keys if already computed (design_keys)."""
    from distributed import as_completed

    results: dict[int, dict] = {}
    futures: dict = {}
    by_key: dict[str, list[Design]] = {}

    def deliver(d: Design, res: dict, ran: bool) -> None:
        results[d.index] = res
        if on_result is not None:
            on_result(d, res, ran)

    keys = design_keys(spec, designs) if keys is None else keys
    for d in designs:
        if d.doc is None:
            deliver(d, {"status": "impossible", "measures": {}, "wall_s": 0.0, "error": d.error}, False)
            continue
        key = keys[d.index]
        if key in cache.entries:
            deliver(d, {**cache.entries[key], "status": "cached"}, False)
            continue
        if key in by_key:
            by_key[key].append(d)
            continue
        by_key[key] = [d]
        fut = client.submit(evaluate_design, d.doc, spec.measures, spec.temperatures, threads,
                            pure=False, retries=retries, key=f"tcpa-map-{spec.name}-{d.index}-{time.time_ns()}")
        futures[fut] = key
    for fut in as_completed(futures):
        key = futures[fut]
        try:
            res = fut.result()
        except Exception as exc:  # noqa: BLE001 - lost workers past the retries: report, go on
            res = {"status": "failed", "measures": {}, "wall_s": math.nan,
                   "error": f"{type(exc).__name__}: {exc}"}
        fut.release()
        cache.add(key, res)
        first, *same = by_key[key]
        deliver(first, {**res, "key": key}, True)
        for d in same:
            deliver(d, {**res, "key": key, "status": "cached" if res["status"] == "done" else res["status"]}, False)
    return results
