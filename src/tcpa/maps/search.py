"""Design search (docs/maps.md, "Design search"): `tcpa optimize FILE.toml` maximises one measure
over bounded design variables, subject to bounds on other measures, with SciPy's differential
evolution on the periodic cell (a derivative-free, population-based search: every generation's
designs run in parallel on the cluster, each through the map's cache), then runs the optimum as
a full finite coil and reports both.

The [optimize] table of a map file:

    objective   the measure to maximise (tcpa.maps.spec.MEASURES, or stroke_percent_<T>C)
    variables   {axis: [low, high]}: numeric config keys or design variables (spring_index, ...)
    constraints {measure: {min = ..., max = ...}}: a design that misses one ranks below every
                design that keeps them all (by how far it misses); an empty touch_temperature
                (turns that never touch up to T_end) satisfies any bound on it
    fixed       {key: value}: other config keys or design variables, held for the search
    turns       the full coil's turns for the check (default 10)
    end         the full coil's end: "guided" (default: its rotation about the axis held and its
                end kept on the axis, as the cell's) or "paper" (loading.end)
    maxiter, popsize, seed   differential evolution's (defaults 6, 5, 0); the population is
                popsize × the number of variables, and it starts from the map's own grid points
                within the bounds (when its axes are the variables and the fixed keys) and a
                Latin hypercube for the rest, so the search ends at least as high as the grid's
                best design
"""

from __future__ import annotations

import itertools
import json
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from ..config import ConfigError, config_from_dict
from .spec import Design, MapSpec, _axis, apply_values

__all__ = ["OptimizeSpec", "maximise", "run_optimize"]

_KEYS = ("objective", "variables", "constraints", "fixed", "turns", "end", "maxiter", "popsize", "seed")


def maximise(evaluate: Callable[[np.ndarray], np.ndarray], bounds: list[tuple[float, float]],
             init: np.ndarray | None = None, maxiter: int = 6, popsize: int = 5, seed: int = 0):
    """Differential evolution maximising a batch objective: evaluate(X (k, n)) -> (k,) values
    (higher is better; -inf for a design that cannot be evaluated), each generation one batch.
    init: the first population (rows inside the bounds; filled up with a Latin hypercube to
    popsize × n rows). Returns (x_best, value_best, every evaluated (X, values))."""
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    lo, hi = np.array(bounds, dtype=float).T
    n = len(bounds)
    size = max(5, popsize * n)
    rng = np.random.default_rng(seed)
    pop = np.zeros((0, n)) if init is None else np.asarray(init, dtype=float).reshape(-1, n)
    if len(pop) < size:
        fill = qmc.scale(qmc.LatinHypercube(d=n, seed=rng).random(size - len(pop)), lo, hi)
        pop = np.vstack([pop, fill])
    history: list[tuple[np.ndarray, np.ndarray]] = []

    def batch(_func, X):
        X = np.array(list(X), dtype=float)
        v = np.asarray(evaluate(X), dtype=float)
        history.append((X, v))
        return list(np.where(np.isfinite(v), -v, 1e300))

    res = differential_evolution(lambda x: 0.0, list(zip(lo, hi)), init=pop, maxiter=maxiter, tol=0.0,
                                 polish=False, workers=batch, updating="deferred", seed=seed)
    X = np.vstack([h[0] for h in history])
    V = np.concatenate([h[1] for h in history])
    k = int(np.nanargmax(np.where(np.isfinite(V), V, -np.inf)))
    return X[k], float(V[k]), (X, V), res


class OptimizeSpec:
    """The checked [optimize] table of a map."""

    def __init__(self, spec: MapSpec):
        t = spec.optimize
        if not t:
            raise ConfigError("optimize", {}, "the map file has no [optimize] table")
        for k in t:
            if k not in _KEYS:
                raise ConfigError(f"optimize.{k}", t[k], "unknown key; allowed in [optimize]: " + ", ".join(_KEYS))
        allowed = list(spec.columns)
        self.objective = t.get("objective")
        if self.objective not in allowed:
            raise ConfigError("optimize.objective", self.objective, "a measure of the map: " + ", ".join(allowed))
        variables = t.get("variables")
        if not isinstance(variables, dict) or not variables:
            raise ConfigError("optimize.variables", variables, "a table {axis = [low, high]}")
        self.variables, self.bounds = [], []
        for name, b in variables.items():
            _axis(name, [0.0])  # the key is a config key or a design variable
            if (not isinstance(b, list) or len(b) != 2 or any(not isinstance(v, (int, float)) or isinstance(v, bool) for v in b)
                    or not b[0] < b[1]):
                raise ConfigError(f"optimize.variables.{name}", b, "must be [low, high] with low < high")
            self.variables.append(name)
            self.bounds.append((float(b[0]), float(b[1])))
        self.constraints = {}
        for m, c in dict(t.get("constraints", {})).items():
            if m not in allowed:
                raise ConfigError(f"optimize.constraints.{m}", c, "a measure of the map: " + ", ".join(allowed))
            if not isinstance(c, dict) or not c or set(c) - {"min", "max"}:
                raise ConfigError(f"optimize.constraints.{m}", c, "must be {min = ..., max = ...} (either or both)")
            if "min" in c and "max" in c and not c["min"] <= c["max"]:
                raise ConfigError(f"optimize.constraints.{m}", c, "an impossible constraint: min > max")
            self.constraints[m] = (float(c.get("min", -math.inf)), float(c.get("max", math.inf)))
        self.fixed = dict(t.get("fixed", {}))
        for k, v in self.fixed.items():
            _axis(k, [v])
            if k in self.variables:
                raise ConfigError(f"optimize.fixed.{k}", v, "is a variable of the search")
        self.turns = t.get("turns", 10.0)
        if not isinstance(self.turns, (int, float)) or isinstance(self.turns, bool) or not 0 < self.turns <= 100:
            raise ConfigError("optimize.turns", self.turns, "must be a number of turns in (0, 100]")
        self.end = t.get("end", "guided")
        if self.end not in ("guided", "paper"):
            raise ConfigError("optimize.end", self.end, "must be 'guided' or 'paper' (the full coil's loading.end)")
        for k, dflt, lo in (("maxiter", 6, 1), ("popsize", 5, 1), ("seed", 0, 0)):
            v = t.get(k, dflt)
            if not isinstance(v, int) or isinstance(v, bool) or v < lo:
                raise ConfigError(f"optimize.{k}", v, f"must be an integer >= {lo}")
            setattr(self, k, v)

    def doc(self, spec: MapSpec, x: np.ndarray) -> dict:
        values = {**self.fixed, **dict(zip(self.variables, (float(v) for v in x)))}
        return apply_values(spec.base, values)

    def score(self, measures: dict, status: str) -> float:
        """The objective where every constraint holds; below every such design, minus the
        total violation, where one does not; -inf where the design could not be evaluated."""
        if status not in ("done", "cached"):
            return -math.inf
        obj = measures.get(self.objective, math.nan)
        if obj is None or not np.isfinite(obj):
            return -math.inf
        miss = 0.0
        for m, (lo, hi) in self.constraints.items():
            v = measures.get(m, math.nan)
            if v is None or not np.isfinite(v):
                if m == "touch_temperature":
                    continue  # never touched up to T_end
                return -math.inf
            miss += max(lo - v, 0.0) + max(v - hi, 0.0)
        return obj if miss == 0.0 else -1e12 - miss

    def grid_points(self, spec: MapSpec) -> np.ndarray:
        """The map's grid points within the bounds (when its axes are the variables and the
        fixed keys, at the fixed values)."""
        names = {a.name: a for a in spec.axes}
        if set(names) != set(self.variables) | set(self.fixed):
            return np.zeros((0, len(self.variables)))
        if any(self.fixed[k] not in names[k].values for k in self.fixed):
            return np.zeros((0, len(self.variables)))
        pts = [p for p in itertools.product(*(names[v].values for v in self.variables))
               if all(lo <= x <= hi for x, (lo, hi) in zip(p, self.bounds))]
        return np.array(pts, dtype=float).reshape(-1, len(self.variables))


def run_optimize(spec: MapSpec, out_dir: str | Path, workers: int | None = None, scheduler: str | None = None,
                 log: Callable[[str], None] = print, connect_timeout: float = 30.0, jobqueue=None) -> dict:
    """The design search of spec's [optimize] table on the cluster, then its optimum as a full
    coil; writes optimize.csv (every evaluation), optimum.json and optimize.md into
    out_dir/<map name>/ and returns optimum.json's content."""
    from ..results import write_atomic
    from ..studies import connect_cluster
    from .measures import evaluate_design
    from .run import DesignCache, evaluate_designs

    opt = OptimizeSpec(spec)
    t0 = time.perf_counter()
    root = Path(out_dir) / spec.name
    client, cluster, threads = connect_cluster(max(2, opt.popsize * len(opt.variables)), workers, scheduler,
                                               connect_timeout, jobqueue)
    rows: list[dict] = []
    try:
        root.mkdir(parents=True, exist_ok=True)
        write_atomic(root / "map.toml", spec.text)
        cache = DesignCache(root / "designs.jsonl")
        generation = [0]

        def evaluate(X: np.ndarray) -> np.ndarray:
            designs = []
            for i, x in enumerate(X):
                doc = opt.doc(spec, x)
                try:
                    config_from_dict(doc)
                    designs.append(Design(i, dict(zip(opt.variables, x)), doc))
                except ConfigError as exc:
                    designs.append(Design(i, dict(zip(opt.variables, x)), None, str(exc)))
            res = evaluate_designs(spec, designs, cache, client, threads)
            scores = np.array([opt.score(res[d.index].get("measures", {}), res[d.index]["status"]) for d in designs])
            for d, s in zip(designs, scores):
                r = res[d.index]
                rows.append({"generation": generation[0], **d.values, "score": s, "status": r["status"],
                             **r.get("measures", {}), "error": r.get("error", "")})
            best = np.nanmax(np.where(np.isfinite(scores), scores, -np.inf))
            log(f"tcpa optimize {spec.name}: generation {generation[0]}, {len(X)} designs, best so far "
                f"{max(r['score'] for r in rows):.6g} ({opt.objective}; this generation {best:.6g})")
            generation[0] += 1
            return scores

        init = opt.grid_points(spec)
        size = max(5, opt.popsize * len(opt.variables))
        if len(init) > size:  # the grid's best first: evaluate it (cached when the map was run)
            sc = evaluate(init)
            init = init[np.argsort(-np.where(np.isfinite(sc), sc, -np.inf))[:size]]
        x_best, v_best, _, _ = maximise(evaluate, opt.bounds, init if len(init) else None, opt.maxiter,
                                        opt.popsize, opt.seed)
        cell = next(r for r in reversed(rows) if all(r[v] == x for v, x in zip(opt.variables, x_best)))
        full_doc = opt.doc(spec, x_best)
        full_doc.setdefault("model", {})["kind"] = "coil"
        full_doc.setdefault("geometry", {})["turns"] = float(opt.turns)
        full_doc.setdefault("loading", {})["end"] = opt.end
        log(f"tcpa optimize {spec.name}: optimum {dict(zip(opt.variables, map(float, x_best)))}, "
            f"{opt.objective} = {v_best:.6g}; checking it as a {opt.turns:g}-turn coil")
        full = client.submit(evaluate_design, full_doc, spec.measures, spec.temperatures, threads,
                             pure=False, key=f"tcpa-optimum-{spec.name}-{time.time_ns()}").result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    import pandas as pd

    table = pd.DataFrame(rows)
    write_atomic(root / "optimize.csv", table.to_csv(index=False, float_format="%.17g"))
    feasible = v_best > -1e12
    out = {"objective": opt.objective, "variables": dict(zip(opt.variables, map(float, x_best))),
           "fixed": opt.fixed, "constraints": {m: list(b) for m, b in opt.constraints.items()},
           "feasible": bool(feasible), "evaluations": len(rows),
           "cell": {k: cell.get(k) for k in spec.columns},
           "full_coil": {"turns": float(opt.turns), "end": opt.end, "status": full["status"], "error": full.get("error", ""),
                         "wall_s": full.get("wall_s"), **full.get("measures", {})},
           "wall_s": time.perf_counter() - t0}
    write_atomic(root / "optimum.json", json.dumps(out, indent=2, default=float, allow_nan=True))
    write_atomic(root / "optimize.md", _report(spec, opt, out, table))
    return out


def _report(spec, opt, out, table) -> str:
    def f(v):
        return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.5g}"

    lines = [f"# Design search on {spec.name}: most {opt.objective}", "",
             f"{out['evaluations']} designs evaluated in {out['wall_s']:.1f} s (differential evolution, "
             f"{opt.maxiter} generations of {max(5, opt.popsize * len(opt.variables))}); variables "
             + ", ".join(f"{v} in [{lo:g}, {hi:g}]" for v, (lo, hi) in zip(opt.variables, opt.bounds))
             + (("; fixed " + ", ".join(f"{k} = {v}" for k, v in opt.fixed.items())) if opt.fixed else "")
             + (("; constraints " + ", ".join(f"{lo:g} <= {m} <= {hi:g}" for m, (lo, hi) in opt.constraints.items()))
                if opt.constraints else "") + ".", "",
             "Optimum: " + ", ".join(f"{k} = {v:.5g}" for k, v in out["variables"].items())
             + ("" if out["feasible"] else " (no design met every constraint: the least violating)"), "",
             f"| measure | periodic cell | {out['full_coil']['turns']:g}-turn coil ({opt.end} end) |",
             "|---|---|---|"]
    for m in spec.columns:
        lines.append(f"| {m} | {f(out['cell'].get(m))} | {f(out['full_coil'].get(m))} |")
    if out["full_coil"]["status"] != "done":
        lines += ["", f"The full coil's run {out['full_coil']['status']}: {out['full_coil']['error']}"]
    lines += ["", "The cell is an infinitely long coil's interior; the full coil adds its two ends "
              "(docs/verification.md, 'The helical-periodic cell'). Every evaluation: optimize.csv."]
    return "\n".join(lines) + "\n"
