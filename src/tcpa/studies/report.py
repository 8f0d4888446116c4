"""A study's outputs: study.csv (one row per variant and increment), study.png (every variant's
curve on one axes, as the paper's figures) and report.md (each of the paper's claims for the
study, whether this run reproduces it, with the numbers). A claim this model does not reproduce
is reported as such."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ..results.files import new_figure, write_atomic, write_figure

__all__ = ["write_outputs", "check_claims", "contraction", "contraction_at", "first_contact"]

COLUMNS = ["variant", "step", "temperature", "load", "length", "strain_initial", "strain_loaded",
           "stroke_percent", "force", "stress"]


def _read(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path) as fh:
        return list(csv.DictReader(fh))


def contraction(rows: list[dict], y: str) -> float:
    """Percent contraction at the last heating increment: the stroke (relative to the loaded
    length) for y = 'stroke_percent', else -100 × strain relative to the undeformed coil."""
    heat = [r for r in rows if r["step"] == "2"]
    if not heat:
        return math.nan
    return _value(heat[-1], y)


def _value(row: dict, y: str) -> float:
    """One curve row's metric, as `contraction` defines it (a strain column: -100 × the strain
    relative to the undeformed coil, %; another column: its value); NaN where it is empty."""
    if row.get(y, "") == "":
        return math.nan
    return -100.0 * float(row["strain_initial"]) if y.startswith("strain") else float(row[y])


def _metric(y: str) -> tuple[str, str]:
    """(the metric's description, its table header) for a study's y column."""
    if y == "stroke_percent":
        return "stroke (% contraction of the loaded length)", "contraction (%)"
    if y == "force":
        return "axial force on the held end (N)", "force (N)"
    return "contraction (% of the undeformed length)", "contraction (%)"


def _heating(rows: list[dict], y: str) -> tuple[list[float], list[float]]:
    """Temperatures (°C) and contractions (%) of the heating increments."""
    T, out = [], []
    for r in rows:
        if r["step"] != "2" or r.get(y, "") == "":
            continue
        T.append(float(r["temperature"]))
        out.append(_value(r, y))
    return T, out


def contraction_at(rows: list[dict], y: str, T: float) -> float:
    """Percent contraction (as `contraction`) at temperature T (°C), linear between increments;
    NaN outside the heated range."""
    Ts, cs = _heating(rows, y)
    for (T0, c0), (T1, c1) in zip(zip(Ts, cs), zip(Ts[1:], cs[1:])):
        if T0 <= T <= T1:
            return c0 if T1 == T0 else c0 + (c1 - c0) * (T - T0) / (T1 - T0)
    return cs[0] if Ts and T == Ts[0] else math.nan


def first_contact(rows: list[dict]) -> tuple[float, float]:
    """(last heating temperature without contact force, first one with it), °C; (T max, NaN) for a
    coil that never touches, (NaN, NaN) for a run without contact columns."""
    heat = [r for r in rows if r["step"] == "2"]
    if not heat or "contact_force" not in heat[0]:
        return math.nan, math.nan
    last_open = float(rows[0]["temperature"])
    for r in heat:
        if r["contact_force"] != "" and float(r["contact_force"]) > 0.0:
            return last_open, float(r["temperature"])
        last_open = float(r["temperature"])
    return last_open, math.nan


def _max_T(rows: list[dict]) -> float:
    heat = [r for r in rows if r["step"] == "2"]
    return float(heat[-1]["temperature"]) if heat else math.nan


def check_claims(kind: str, c: dict[str, float], curves: dict[str, list[dict]], y: str) -> list[tuple[str, bool | None, str]]:
    """(claim, reproduced?, numbers) for the study kind; c: contraction (%) per variant at the
    maximum temperature. None: the claim could not be checked (a variant is missing)."""
    out: list[tuple[str, bool | None, str]] = []

    def have(*names):
        return all(n in c and not math.isnan(c[n]) for n in names)

    def claim(text, names, test, numbers):
        if have(*names):
            out.append((text, bool(test()), numbers()))
        else:
            out.append((text, None, "missing variant(s): " + ", ".join(n for n in names if not have(n))))

    f = lambda n: f"{n} {c[n]:+.3f} %"  # noqa: E731
    if kind == "validation":
        claim("the validation coil contracts on heating (positive stroke at the maximum temperature)",
              ["reference"], lambda: c["reference"] > 0, lambda: f("reference"))
        if "reference" in curves:
            heat = [(float(r["temperature"]), float(r["stroke_percent"])) for r in curves["reference"]
                    if r["step"] == "2" and r["stroke_percent"] != ""]
            mid = [s for T, s in heat if 50.0 <= T <= 90.0]
            claim("with the temperature-driven softening up to ~80 °C first (the stroke falls "
                  "somewhere between 50 and 90 °C)", ["reference"],
                  lambda: any(b < a for a, b in zip(mid, mid[1:])),
                  lambda: (f"stroke from {mid[0]:+.3f} % down to {min(mid):+.3f} % between 50 and 90 °C"
                           if mid else "no increments between 50 and 90 °C"))
    elif kind == "chirality":
        claim("homochiral contracts", ["homochiral"], lambda: c["homochiral"] > 0, lambda: f("homochiral"))
        claim("heterochiral extends", ["heterochiral"], lambda: c["heterochiral"] < 0, lambda: f("heterochiral"))
    elif kind == "partitions":
        claim("5 and 20 partitions differ by < 5 % at the maximum temperature", ["n5", "n20"],
              lambda: abs(c["n5"] - c["n20"]) < 0.05 * abs(c["n20"]),
              lambda: f"{f('n5')}, {f('n20')}; difference "
                      f"{100 * abs(c['n5'] - c['n20']) / abs(c['n20']):.2f} % of n20")
    elif kind == "twist":
        names = [n for n in ("a0", "a10", "a20", "a30", "a42", "a60", "a80") if n in c]
        vals = [c[n] for n in names]
        claim("α_f = 0 extends", ["a0"], lambda: c["a0"] < 0, lambda: f("a0"))
        claim("stroke grows with α_f", names[:1] + names[-1:],
              lambda: all(b >= a for a, b in zip(vals, vals[1:])),
              lambda: ", ".join(f(n) for n in names))
        claim("and saturates (the gain from 60° to 80° is less than from 20° to 42°)",
              ["a20", "a42", "a60", "a80"],
              lambda: (c["a80"] - c["a60"]) < (c["a42"] - c["a20"]),
              lambda: f"60→80°: {c['a80'] - c['a60']:+.3f}, 20→42°: {c['a42'] - c['a20']:+.3f} points")
    elif kind == "anisotropy":
        claim("Mat-1 extends", ["mat1"], lambda: c["mat1"] < 0, lambda: f("mat1"))
        if "mat1" in curves:
            heat = [r for r in curves["mat1"] if r["step"] == "2" and r[y] != ""]
            hot = [float(r["stroke_percent"]) for r in heat if float(r["temperature"]) >= 80.0]
            claim("with a small contraction above ~80 °C (its stroke rises again there)", ["mat1"],
                  lambda: len(hot) > 1 and hot[-1] > min(hot),
                  lambda: (f"min above 80 °C {min(hot):+.3f} %, at the end {hot[-1]:+.3f} %" if hot
                           else "no increments above 80 °C"))
        claim("Mat-2 ≈ Mat-4 (within 10 %)", ["mat2", "mat4"],
              lambda: abs(c["mat2"] - c["mat4"]) <= 0.10 * abs(c["mat4"]),
              lambda: f"{f('mat2')}, {f('mat4')}")
        claim("Mat-3 extends more than Mat-1", ["mat1", "mat3"], lambda: c["mat3"] < c["mat1"],
              lambda: f"{f('mat3')}, {f('mat1')}")
    elif kind == "cte":
        claim("case (a) extends", ["a"], lambda: c["a"] < 0, lambda: f("a"))
        claim("(b) and (c) contract less than the reference", ["b", "c", "reference"],
              lambda: c["b"] < c["reference"] and c["c"] < c["reference"],
              lambda: f"{f('b')}, {f('c')}, {f('reference')}")
        claim("(c) contracts more than (b)", ["b", "c"], lambda: c["c"] > c["b"],
              lambda: f"{f('c')}, {f('b')}")
        claim("(f) gives the reference's stroke (within 5 %)", ["f", "reference"],
              lambda: abs(c["f"] - c["reference"]) <= 0.05 * abs(c["reference"]),
              lambda: f"{f('f')}, {f('reference')}")
    elif kind == "core-shell":
        names = [n for n in sorted(c) if n.startswith("R")]
        vals = [c[n] for n in names]
        claim("stroke falls as R_E grows", names[:1] + names[-1:],
              lambda: all(b <= a for a, b in zip(vals, vals[1:])),
              lambda: ", ".join(f(n) for n in names))
    return out


def write_outputs(study, root: Path, results: dict[str, dict], wall: float) -> list[tuple[str, bool | None, str]]:
    """Write study.csv, study.png and report.md under root; return the claims checked, as
    (claim, reproduced: True / False / None = not checked, the numbers), those at the maximum
    temperature first, then those compared again before any coil closes."""
    curves = {name: _read(root / name / "curve.csv") for name in results}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for name, rows in curves.items():
        for r in rows:
            w.writerow([name] + [r.get(k, "") for k in COLUMNS[1:]])
    write_atomic(root / "study.csv", buf.getvalue())
    _plot(study, root / "study.png", curves)
    c = {name: contraction(rows, study.y) for name, rows in curves.items() if rows}
    metric, header = _metric(study.y)
    lines = [f"# Study `{study.name}`: {study.title}", "",
             f"Wall time {wall:.1f} s. Metric: {metric} at the last heating increment.", "",
             f"| variant | status | wall (s, of the run that made it) | T max (°C) | {header} | turns touch at (°C) |",
             "|---|---|---|---|---|---|"]
    touch = {name: first_contact(rows) for name, rows in curves.items() if rows}
    for name, res in results.items():
        rows = curves.get(name, [])
        val = c.get(name, math.nan)
        t = touch.get(name, (math.nan, math.nan))[1]
        wall_v = res.get("wall_s", math.nan)
        if res["status"] == "reused" and res.get("summary"):  # the run that made the files
            wall_v = res["summary"].get("timings_s", {}).get("total", wall_v)
        lines.append(f"| {name} | {res['status']} | {wall_v:.1f} | "
                     f"{_max_T(rows):.1f} | {val:+.4f} | {'–' if math.isnan(t) else f'{t:.1f}'} |")
    pictures = [name for name in results if (root / name / "coil.png").exists()]
    if pictures:  # each variant's coil.png (tcpa.render), undeformed and at its last increment
        lines += ["", "Each variant's coil, undeformed and at its last increment (its coil.png):", ""]
        lines += [f"![{name}]({name}/coil.png)" for name in pictures]
    failed = [n for n, r in results.items() if r["status"] == "failed"]
    if failed:
        lines += ["", "Failed variants (their converged increments are in their folders):"]
        lines += [f"- {n}: {results[n].get('error', '')}" for n in failed]
    perf = {name: (res.get("summary") or {}).get("performance") for name, res in results.items()}
    perf = {n: p for n, p in perf.items() if p and (p["mode"] != "isotonic" or "work_mJ" in p)}
    if perf and all(p["mode"] == "isotonic" for p in perf.values()) and len({p["load_N"] for p in perf.values()}) > 1:
        lines += _load_stroke(perf)
        _plot_load_stroke(study, root / "load_stroke.png", perf)
    elif perf and all(p["mode"] == "isometric" for p in perf.values()):
        lines += _isometric(perf)
    lines += ["", "## The paper's claims", ""]
    claims = check_claims(study.claims, c, curves, study.y)
    checked = list(claims)
    if not claims:
        lines.append("(this study names no claims)")
    lines += _claim_lines(claims)
    # Closed coils all stop near their solid length, so at the maximum temperature a claim that
    # compares strokes may only compare closed lengths: the same claims once more at the last
    # temperature at which no variant's turns touch yet.
    closing = [v for v in touch.values() if not math.isnan(v[1])]
    if closing and len(c) == len(results):
        T_open = min(v[0] for v in touch.values())
        c_open = {name: contraction_at(curves[name], study.y, T_open) for name in c}
        first_heat = max(_heating(curves[n], study.y)[0][0] for n in c)
        open_claims = check_claims(study.claims, c_open, {}, study.y) if T_open >= first_heat else []
        if open_claims:
            lines += ["", f"### Before any coil closes (at {T_open:g} °C, the last temperature at which "
                      "no variant's turns carry contact force)", ""]
            again = [(text.replace("at the maximum temperature", f"at {T_open:g} °C"), ok, n)
                     for text, ok, n in open_claims]
            lines += _claim_lines(again)
            checked += again
    write_atomic(root / "report.md", "\n".join(lines) + "\n")
    return checked


def _claim_lines(claims) -> list[str]:
    """report.md's line per (claim, reproduced?, numbers)."""
    verdict = {True: "REPRODUCED", False: "NOT REPRODUCED", None: "NOT CHECKED"}
    return [f"- **{verdict[ok]}** — {text}: {numbers}" for text, ok, numbers in claims]


def _plot(study, path: Path, curves: dict[str, list[dict]]) -> None:
    fig = new_figure((6, 4.2))
    ax = fig.subplots()
    for name, rows in curves.items():
        heat = [r for r in rows if r["step"] == "2" and r.get(study.y, "") != ""]
        if not heat:
            continue
        x = [float(r[study.x]) for r in heat]
        y = [float(r[study.y]) * (100.0 if study.y.startswith("strain") else 1.0) for r in heat]
        ax.plot(x, y, "o-", ms=2.5, label=variant_label(study, name))
    ax.set_xlabel("temperature (°C)" if study.x == "temperature" else study.x)
    ax.set_ylabel("stroke (% of loaded length)" if study.y == "stroke_percent"
                  else f"{study.y} (%)" if study.y.startswith("strain") else _metric(study.y)[0])
    ax.set_title(study.title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    write_figure(path, fig)


def _load_stroke(perf: dict[str, dict]) -> list[str]:
    """report.md's load–stroke section: per load the stroke, the work against the load and the
    specific work, and the load of peak work (docs/model.md, "Load modes")."""
    rows = sorted(perf.items(), key=lambda kv: kv[1]["load_N"])
    lines = ["", "## Load, stroke and work (at the last heating increment)", "",
             "| variant | load (N) | stroke (%) | work (mJ) | specific work (J/kg) |", "|---|---|---|---|---|"]
    for name, p in rows:
        stroke = 100.0 * (p["length_loaded_mm"] - p["length_hot_mm"]) / p["length_loaded_mm"]
        lines.append(f"| {name} | {p['load_N']:g} | {stroke:+.4f} | {p['work_mJ']:.5g} | "
                     f"{p['specific_work_J_per_kg']:.5g} |")
    best_name, best = max(rows, key=lambda kv: kv[1]["work_mJ"])
    where = ("the heaviest load studied: the peak may lie beyond it" if best is rows[-1][1]
             else "the lightest load studied" if best is rows[0][1] else "between the lightest and heaviest")
    lines += ["", f"Peak work {best['work_mJ']:.5g} mJ ({best['specific_work_J_per_kg']:.5g} J/kg) at "
              f"{best['load_N']:g} N ({best_name}; {where})."]
    return lines


def _isometric(perf: dict[str, dict]) -> list[str]:
    """report.md's isometric section: passive force at T0 and the peak force on heating."""
    lines = ["", "## Blocked force", "",
             "| variant | passive force at T0 (N) | peak force (N) | at (°C) | peak blocked force (N) | "
             "peak stress (MPa) | force at T max (N) |", "|---|---|---|---|---|---|---|"]
    for name, p in perf.items():
        if "peak_force_N" not in p:
            lines.append(f"| {name} | {p['passive_force_N']:.5g} | – | – | – | – | – |")
            continue
        lines.append(f"| {name} | {p['passive_force_N']:.5g} | {p['peak_force_N']:.5g} | "
                     f"{p['peak_temperature_C']:g} | {p['peak_blocked_force_N']:+.5g} | "
                     f"{p['peak_stress_MPa']:.4g} | {p['force_at_T_end_N']:.5g} |")
    return lines


def _plot_load_stroke(study, path: Path, perf: dict[str, dict]) -> None:
    """load_stroke.png: stroke (%) and work (mJ) at the last heating increment against the load."""
    rows = sorted(perf.values(), key=lambda p: p["load_N"])
    P = [p["load_N"] for p in rows]
    stroke = [100.0 * (p["length_loaded_mm"] - p["length_hot_mm"]) / p["length_loaded_mm"] for p in rows]
    fig = new_figure((6, 4.2))
    ax = fig.subplots()
    ax.plot(P, stroke, "o-", ms=3, color="tab:blue")
    ax.set_xlabel("load (N)")
    ax.set_ylabel("stroke (% of loaded length)", color="tab:blue")
    ax2 = ax.twinx()
    ax2.plot(P, [p["work_mJ"] for p in rows], "s--", ms=3, color="tab:red")
    ax2.set_ylabel("work against the load (mJ)", color="tab:red")
    ax.set_title(study.title, fontsize=9)
    ax.grid(alpha=0.3)
    write_figure(path, fig)


# how the paper and muscle designers name what a variant changes
_SYMBOLS = {("twist", "surface_angle"): lambda v: f"α_f = {v:g}°",
            ("twist", "chirality"): lambda v: str(v),
            ("twist", "partitions"): lambda v: f"n = {v}",
            ("twist", "sampling"): lambda v: f"{v} sampling",
            ("material", "variant"): lambda v: {"mat1": "Mat-1", "mat2": "Mat-2", "mat3": "Mat-3",
                                                "mat4": "Mat-4"}.get(v, f"CTE ({v[-1]})" if str(v).startswith("cte_") else str(v)),
            ("material", "thermal_strain"): lambda v: f"{v} CTE",
            ("core", "radius"): lambda v: f"R_E = {v:g} mm",
            ("loading", "load"): lambda v: f"P = {v:g} N",
            ("loading", "prestrain"): lambda v: f"ε = {100 * v:g} %"}


def variant_label(study, name: str) -> str:
    """A variant's legend entry in the paper's terms (α_f = 42°, n = 20, Mat-1, R_E = 0.2 mm,
    P = 0.1 N, ...) from what it overrides, or its name where nothing maps."""
    variant = next((v for v in study.variants if v.name == name), None)
    if variant is None:
        return name
    parts = [_SYMBOLS[(sec, key)](value) for sec, table in variant.overrides.items() if isinstance(table, dict)
             for key, value in table.items() if (sec, key) in _SYMBOLS]
    return ", ".join(parts) if parts else name
