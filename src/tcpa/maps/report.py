"""A map's outputs (docs/maps.md, "Outputs"): map.csv, a heat map per measure over each pair of
axes, the Pareto fronts of stroke against blocked stress and against specific work, and
report.md with the best designs per measure and the trends along each axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..results import write_atomic
from .spec import MapSpec

__all__ = ["UNITS", "map_table", "pareto_front", "write_map_outputs"]

UNITS = {"stroke_percent": "%", "touch_temperature": "°C", "blocked_force": "N", "blocked_stress": "MPa",
         "work": "mJ", "specific_work": "J/kg", "stiffness": "N/mm"}
#: the Pareto fronts drawn: (x measure, y measure), both maximised
FRONTS = (("blocked_stress", "stroke_percent"), ("specific_work", "stroke_percent"))


def _unit(col: str) -> str:
    return "%" if col.startswith("stroke_percent") else UNITS.get(col, "")


def map_table(spec: MapSpec, designs, results: dict):
    """map.csv as a DataFrame: per design its index, every axis value, every measure, status,
    wall time (s) and error."""
    import pandas as pd

    rows = []
    for d in designs:
        r = results[d.index]
        m = r.get("measures", {})
        rows.append({"design": d.index, **d.values, **{c: m.get(c, np.nan) for c in spec.columns},
                     "status": r["status"], "wall_s": r.get("wall_s", np.nan), "error": r.get("error", "")})
    return pd.DataFrame(rows)


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in both x and y (both maximised), by
    decreasing x."""
    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    order = ok[np.lexsort((-y[ok], -x[ok]))]
    front, best = [], -np.inf
    for i in order:
        if y[i] > best:
            front.append(i)
            best = y[i]
    return np.array(front, dtype=np.int64)


def _cut(table, spec: MapSpec, keep: tuple[str, ...]):
    """The rows with every axis but `keep` at its fixed value."""
    sel = np.ones(len(table), dtype=bool)
    for a in spec.axes:
        if a.name not in keep:
            sel &= (table[a.name] == spec.fixed[a.name]).to_numpy()
    return table[sel]


def _heatmap(table, spec: MapSpec, measure: str, ax_x, ax_y, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sub = _cut(table, spec, (ax_x.name, ax_y.name))
    Z = np.full((len(ax_y.values), len(ax_x.values)), np.nan)
    for _, row in sub.iterrows():
        Z[ax_y.values.index(row[ax_y.name]), ax_x.values.index(row[ax_x.name])] = row[measure]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(ax_x.values)), [f"{v:g}" if ax_x.numeric else str(v) for v in ax_x.values],
                  rotation=45 if len(ax_x.values) > 8 else 0)
    ax.set_yticks(range(len(ax_y.values)), [f"{v:g}" if ax_y.numeric else str(v) for v in ax_y.values])
    ax.set_xlabel(ax_x.name)
    ax.set_ylabel(ax_y.name)
    others = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                       for k, v in spec.fixed.items() if k not in (ax_x.name, ax_y.name))
    ax.set_title(f"{spec.name}: {measure} ({_unit(measure)})" + (f"\n{others}" if others else ""), fontsize=9)
    fig.colorbar(im, ax=ax, label=f"{measure} ({_unit(measure)})")
    if Z.size <= 150:
        for (i, j), v in np.ndenumerate(Z):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.3g}", ha="center", va="center", fontsize=6, color="w")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _front_plot(table, xm: str, ym: str, idx: np.ndarray, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ax.scatter(table[xm], table[ym], s=8, c="0.7", label="designs")
    f = table.iloc[idx]
    ax.plot(f[xm], f[ym], "o-", c="C3", ms=4, label="Pareto front")
    ax.set_xlabel(f"{xm} ({_unit(xm)})")
    ax.set_ylabel(f"{ym} ({_unit(ym)})")
    ax.set_title(title, fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        return "—" if not np.isfinite(v) else f"{(v if v != 0 else 0.0):.4g}"
    return str(v)


#: measures whose best design is the lowest (the earliest touch); the others the highest
LOWEST = ("touch_temperature",)


def write_map_outputs(spec: MapSpec, designs, results: dict, out: Path, wall_s: float) -> dict:
    """Write map.csv, the heat maps, the Pareto fronts and report.md into out; return
    {file kind: [paths]}."""
    table = map_table(spec, designs, results)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "map.csv", table.to_csv(index=False, float_format="%.17g"))
    written: dict[str, list] = {"csv": [out / "map.csv"], "heatmaps": [], "fronts": []}
    axes = {a.name: a for a in spec.axes}
    done = table[table["status"].isin(["done", "cached"])]
    for m in spec.columns:
        if not done[m].notna().any():
            continue
        for x, y in spec.heatmaps:
            p = out / f"heatmap_{m}__{x}__{y}.png"
            _heatmap(table, spec, m, axes[x], axes[y], p)
            written["heatmaps"].append(p)
    fronts = {}
    for xm, ym in FRONTS:
        if xm in table and ym in table:
            idx = pareto_front(table[xm].to_numpy(float), table[ym].to_numpy(float))
            name = f"pareto_{ym}__{xm}"
            front = table.iloc[idx]
            write_atomic(out / f"{name}.csv", front.to_csv(index=False, float_format="%.17g"))
            _front_plot(table, xm, ym, idx, out / f"{name}.png", f"{spec.name}: {ym} against {xm}")
            written["fronts"] += [out / f"{name}.csv", out / f"{name}.png"]
            fronts[(xm, ym)] = front
    write_atomic(out / "report.md", _report(spec, table, fronts, wall_s))
    written["report"] = [out / "report.md"]
    return written


def _report(spec: MapSpec, table, fronts: dict, wall_s: float) -> str:
    names = [a.name for a in spec.axes]
    counts = table["status"].value_counts().to_dict()
    ran = table[table["status"] == "done"]
    lines = [f"# Map {spec.name}: {spec.title}", "",
             f"{len(table)} designs ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))}) in "
             f"{wall_s:.1f} s" + (f"; {len(ran) / wall_s:.2f} designs per second, {ran['wall_s'].mean():.2f} s "
                                  "per design on a worker" if len(ran) and wall_s > 0 else "") + ".", "",
             "Axes: " + "; ".join(f"{a.name} = {', '.join(_fmt(v) for v in a.values)}" for a in spec.axes), ""]
    ok = table[table["status"].isin(["done", "cached"])]
    lines += ["## Best designs", "", "The highest of each measure (the touch temperature: the lowest, where turns "
              "close first).", "", "| measure | best | " + " | ".join(names) + " |",
              "|---|---|" + "---|" * len(names)]
    for m in spec.columns:
        col = ok[m]
        if not col.notna().any():
            continue
        best = ok.loc[col.idxmin() if m in LOWEST else col.idxmax()]
        lines.append(f"| {m} ({_unit(m)}) | {_fmt(best[m])} | " + " | ".join(_fmt(best[n]) for n in names) + " |")
    lines += ["", "## Trends along each axis", "",
              "Each axis swept with the others at " + ", ".join(f"{k} = {_fmt(v)}" for k, v in spec.fixed.items())
              + ".", ""]
    for a in spec.axes:
        if len(a.values) < 2:
            continue
        sub = _cut(table, spec, (a.name,)).set_index(a.name)
        cols = [m for m in spec.columns if sub[m].notna().any()]
        lines += [f"### {a.name}", "", f"| {a.name} | " + " | ".join(f"{m} ({_unit(m)})" for m in cols) + " |",
                  "|---|" + "---|" * len(cols)]
        for v in a.values:
            if v in sub.index:
                row = sub.loc[v]
                lines.append(f"| {_fmt(v)} | " + " | ".join(_fmt(row[m]) for m in cols) + " |")
        lines.append("")
    for (xm, ym), front in fronts.items():
        lines += [f"## Pareto front: {ym} against {xm}", "", f"{len(front)} designs (pareto_{ym}__{xm}.csv): "
                  + "; ".join(f"{_fmt(r[ym])} % at {_fmt(r[xm])} {_unit(xm)} ("
                              + ", ".join(f"{n} {_fmt(r[n])}" for n in names) + ")"
                              for _, r in front.head(8).iterrows()), ""]
    bad = table[table["status"].isin(["failed", "impossible"])]
    if len(bad):
        lines += ["## Designs not computed", ""]
        for _, r in bad.head(20).iterrows():
            lines.append(f"- design {r['design']} ({', '.join(f'{n} {_fmt(r[n])}' for n in names)}): "
                         f"{r['status']}: {r['error']}")
        if len(bad) > 20:
            lines.append(f"- … and {len(bad) - 20} more (map.csv)")
    return "\n".join(lines) + "\n"
