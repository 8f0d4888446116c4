"""Calibration of material parameters to measured curves (docs/calibration.md): `tcpa calibrate
FILE.toml` and `tcpa.calibrate(...)` fit chosen [material] parameters (rubbery moduli, Tg, the
sigmoid rate, a CTE scale `cte_scale`, ...) by bounded least squares (SciPy's `least_squares`, trust-region reflective,
finite-difference Jacobian) to one or more measured curves, each run on the periodic cell (or the
full coil) with its own geometry and load, and report the fitted values with their uncertainty
from the Jacobian.

A calibration file:

    [calibrate]
    name = "rubbery"
    parameters = { E11_rubbery = [100.0, 1000.0], G12_rubbery = [10.0, 500.0] }  # [low, high]
    start = { E11_rubbery = 250.0 }          # optional; default the preset's value
    model = "periodic"                       # or "coil"
    [base]                                   # overrides of the default config
    [[curve]]
    file = "blocked.csv"                     # columns temperature (°C) and force (N) or stroke_percent
    mode = "isometric"                       # or "isotonic"
    geometry = { coil_diameter = 4.35, fiber_diameter = 1.0, pitch = 4.57 }
    loading = { prestrain = 0.0 }            # isometric; isotonic: { load = 0.1 }
    sigma = 0.002                            # optional: the measurement's standard error (its unit)

Each curve's residuals are (model − measured) / σ at its measured temperatures (the model's
heating branch interpolated); without σ, the measured range / 100. The covariance is
s² (Jᵀ J)⁻¹ with s² the residuals' mean square over m − n degrees of freedom (σ given: 1), its
square roots the reported standard errors. A fit that ends on a bound, or stops without
converging, says so.
"""

from __future__ import annotations

import copy
import json
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import ConfigError, config_from_dict

__all__ = ["CalibrationSpec", "Curve", "calibrate", "load_calibration"]

_PARAMS = ("E11_glassy", "E11_rubbery", "E22_glassy", "E22_rubbery", "G12_glassy", "G12_rubbery", "nu12",
           "nu23", "Tg", "sigmoid_rate", "cte_scale", "density")


@dataclass(frozen=True)
class Curve:
    file: str
    mode: str  #: 'isotonic' or 'isometric'
    column: str  #: 'stroke_percent' or 'force'
    T: np.ndarray  #: °C
    y: np.ndarray  #: % or N
    doc: dict  #: the curve's config overrides (geometry, loading)
    sigma: float


@dataclass(frozen=True)
class CalibrationSpec:
    name: str
    parameters: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    start: np.ndarray
    model: str
    base: dict
    curves: tuple[Curve, ...]
    sigma_given: bool
    text: str

    def doc(self, x: np.ndarray, curve: Curve) -> dict:
        """The config document of one curve at parameters x."""
        d = _merge(_merge(self.base, curve.doc), {"model": {"kind": self.model},
                                                   "material": dict(zip(self.parameters, map(float, x)))})
        d.setdefault("loading", {})["mode"] = curve.mode
        d["loading"].setdefault("T_end", float(curve.T.max()))
        if curve.mode == "isometric":
            d["loading"]["load"] = 0.0
        d.setdefault("output", {}).update({"xdmf": False, "plot": False, "render": False})
        return d


def _merge(a: dict, b: dict) -> dict:
    out = copy.deepcopy(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def _read_curve(path: Path, mode: str, i: int) -> tuple[str, np.ndarray, np.ndarray]:
    import csv

    want = "force" if mode == "isometric" else "stroke_percent"
    where = f"curve[{i}].file = '{path}'"
    try:
        rows = [r for r in csv.reader(path.read_text().splitlines()) if r and any(c.strip() for c in r)]
    except OSError as exc:
        raise ConfigError(f"curve[{i}].file", str(path), f"cannot be read ({exc.strerror})") from None
    head = [h.strip().split(" (")[0] for h in rows[0]] if rows else []
    if "temperature" not in head or want not in head:
        raise ConfigError(where, head, f"needs the columns temperature and {want} (a {mode} test)")
    a, b = head.index("temperature"), head.index(want)
    T, y = [], []
    for k, r in enumerate(rows[1:], start=2):
        try:
            T.append(float(r[a]))
            y.append(float(r[b]))
        except (ValueError, IndexError):
            raise ConfigError(where, r, f"row {k}: temperature and {want} must be numbers") from None
    if len(T) < 2:
        raise ConfigError(where, len(T), "needs at least 2 rows")
    if any(t1 <= t0 for t0, t1 in zip(T, T[1:])):
        k = next(j for j in range(1, len(T)) if T[j] <= T[j - 1]) + 2
        raise ConfigError(where, T[k - 2], f"row {k}: the temperature must increase (a heating curve)")
    return want, np.array(T), np.array(y)


def load_calibration(path: str | Path) -> CalibrationSpec:
    """Read and check a calibration file (every curve file too) before anything runs."""
    path = Path(path)
    try:
        text = path.read_text()
        doc = tomllib.loads(text)
    except OSError as exc:
        raise ConfigError("calibration", str(path), f"cannot be read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("calibration", str(path), f"not valid TOML ({exc})") from None
    for k in doc:
        if k not in ("calibrate", "base", "curve"):
            raise ConfigError(k, doc[k], "unknown table in a calibration file; allowed: [calibrate], [base], [[curve]]")
    head = doc.get("calibrate", {})
    for k in head:
        if k not in ("name", "parameters", "start", "model"):
            raise ConfigError(f"calibrate.{k}", head[k], "unknown key; allowed: name, parameters, start, model")
    params = head.get("parameters")
    if not isinstance(params, dict) or not params:
        raise ConfigError("calibrate.parameters", params, "a table {material key = [low, high]}")
    names, lo, hi = [], [], []
    for k, b in params.items():
        if k not in _PARAMS:
            raise ConfigError(f"calibrate.parameters.{k}", b, "a [material] parameter: " + ", ".join(_PARAMS))
        if (not isinstance(b, list) or len(b) != 2 or not all(isinstance(v, (int, float)) for v in b)
                or not b[0] < b[1]):
            raise ConfigError(f"calibrate.parameters.{k}", b, "must be [low, high] with low < high")
        names.append(k)
        lo.append(float(b[0]))
        hi.append(float(b[1]))
    model = head.get("model", "periodic")
    if model not in ("periodic", "coil"):
        raise ConfigError("calibrate.model", model, "must be 'periodic' or 'coil'")
    base = doc.get("base", {})
    from .config import resolve

    try:
        preset = resolve(config_from_dict(_merge(base, {"model": {"kind": model}}))).material
    except ConfigError as exc:
        raise ConfigError(f"base: {exc.key}", exc.value, exc.allowed) from None
    start = dict(head.get("start", {}))
    x0 = []
    for k, a, b in zip(names, lo, hi):
        v = float(start.get(k, getattr(preset, k) if getattr(preset, k) is not None else 1.0))  # cte_scale: 1
        if not a <= v <= b:
            raise ConfigError(f"calibrate.start.{k}", v, f"must lie within its bounds [{a:g}, {b:g}]")
        x0.append(v)
    raw = doc.get("curve", [])
    if not isinstance(raw, list) or not raw:
        raise ConfigError("curve", raw, "a calibration needs at least one [[curve]]")
    curves, given = [], []
    for i, c in enumerate(raw):
        mode = c.get("mode")
        if mode not in ("isotonic", "isometric"):
            raise ConfigError(f"curve[{i}].mode", mode, "must be 'isotonic' or 'isometric'")
        geo = c.get("geometry")
        need = ("coil_diameter", "fiber_diameter", "pitch")
        if not isinstance(geo, dict) or any(k not in geo for k in need):
            raise ConfigError(f"curve[{i}].geometry", geo, "each measured curve needs its geometry: "
                              + ", ".join(need))
        load = c.get("loading", {})
        if mode == "isotonic" and "load" not in load:
            raise ConfigError(f"curve[{i}].loading", load, "an isotonic curve needs its loading.load (N)")
        if "file" not in c:
            raise ConfigError(f"curve[{i}].file", None, "each curve needs its CSV file")
        f = Path(c["file"])
        f = f if f.is_absolute() else path.parent / f
        column, T, y = _read_curve(f, mode, i)
        sigma = c.get("sigma")
        given.append(sigma is not None)
        if sigma is not None and not (isinstance(sigma, (int, float)) and sigma > 0):
            raise ConfigError(f"curve[{i}].sigma", sigma, "must be a number > 0")
        sig = float(sigma) if sigma is not None else max(float(np.ptp(y)), 1e-12) / 100.0
        cdoc = {"geometry": dict(geo), "loading": dict(load)}
        curve = Curve(str(f), mode, column, T, y, cdoc, sig)
        curves.append(curve)
    spec = CalibrationSpec(str(head.get("name", path.stem)), tuple(names), np.array(lo), np.array(hi),
                           np.array(x0), model, base, tuple(curves), all(given), text)
    for i, c in enumerate(spec.curves):
        try:
            cfg = config_from_dict(spec.doc(spec.start, c))
        except ConfigError as exc:
            raise ConfigError(f"curve[{i}]: {exc.key}", exc.value, exc.allowed) from None
        if c.T.min() < cfg.loading.T0:
            raise ConfigError(f"curve[{i}].file", c.file, f"its temperatures start below loading.T0 = {cfg.loading.T0:g} °C")
    return spec


def _model_curve(spec: CalibrationSpec, x: np.ndarray, curve: Curve) -> np.ndarray:
    from .simulation import simulate

    res = simulate(config_from_dict(spec.doc(x, curve)), keep_fields=False)
    c = res.curve
    start = c[c["step"] == 1].iloc[-1:]
    heat = c[c["step"] == 2]
    T = np.concatenate([start["temperature"], heat["temperature"]])
    y = np.concatenate([start[curve.column], heat[curve.column]])
    return np.interp(curve.T, T, y)


def calibrate(spec: CalibrationSpec | str | Path, out_dir: str | Path | None = None, log=None,
              max_nfev: int = 60) -> dict:
    """Fit spec's parameters; with out_dir write fit.json, fit.png and fitted.toml (the base
    config with the fitted material, ready to run). Returns fit.json's content."""
    from scipy.optimize import least_squares

    from .solve.stepping import StepFailure

    if not isinstance(spec, CalibrationSpec):
        spec = load_calibration(spec)
    t0 = time.perf_counter()
    evals = [0]
    failures: list[str] = []

    def residuals(x):
        evals[0] += 1
        out = []
        for c in spec.curves:
            try:
                out.append((_model_curve(spec, x, c) - c.y) / c.sigma)
            except StepFailure as exc:
                failures.append(f"{dict(zip(spec.parameters, x))}: {exc}")
                out.append(np.full(len(c.y), 1e3))
        r = np.concatenate(out)
        if log is not None:
            log(f"tcpa calibrate {spec.name}: evaluation {evals[0]}: "
                + ", ".join(f"{k} = {v:.6g}" for k, v in zip(spec.parameters, x)) + f", rms {np.sqrt(np.mean(r * r)):.4g}")
        return r

    res = least_squares(residuals, spec.start, bounds=(spec.lower, spec.upper), x_scale=np.abs(spec.start) + 1e-12,
                        diff_step=1e-4, max_nfev=max_nfev, method="trf")
    m, n = len(res.fun), len(res.x)
    J = res.jac
    s2 = 1.0 if spec.sigma_given else (2.0 * res.cost / (m - n) if m > n else math.nan)
    try:
        cov = np.linalg.inv(J.T @ J) * s2
        std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        cov, std = np.full((n, n), np.nan), np.full(n, np.inf)
    tol = 1e-6 * (spec.upper - spec.lower)
    at_lo, at_hi = res.x <= spec.lower + tol, res.x >= spec.upper - tol
    problems = [f"{k} at its {'lower' if lo else 'upper'} bound ({v:g})"
                for k, v, lo, hi in zip(spec.parameters, res.x, at_lo, at_hi) if lo or hi]
    if res.status == 0:
        problems.append(f"no convergence in {res.nfev} evaluations (max_nfev)")
    if failures:
        problems.append(f"{len(failures)} model runs failed to converge (residuals 1e3 there)")
    out = {"name": spec.name, "model": spec.model, "success": bool(res.success and not problems),
           "status": "fitted" if not problems else "; ".join(problems), "message": res.message,
           "evaluations": int(evals[0]), "cost": float(res.cost), "rms_residual": float(np.sqrt(np.mean(res.fun ** 2))),
           "degrees_of_freedom": m - n, "sigma_given": spec.sigma_given,
           "parameters": {k: {"value": float(v), "std": float(e), "start": float(s), "bounds": [float(a), float(b)],
                              "at_bound": bool(lo or hi)}
                          for k, v, e, s, a, b, lo, hi in zip(spec.parameters, res.x, std, spec.start, spec.lower,
                                                              spec.upper, at_lo, at_hi)},
           "correlation": (cov / np.outer(std, std)).tolist() if np.all(std > 0) and np.all(np.isfinite(std)) else None,
           "wall_s": time.perf_counter() - t0}
    if out_dir is not None:
        _write(spec, res.x, out, Path(out_dir))
    return out


def _write(spec: CalibrationSpec, x: np.ndarray, fit: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .config import to_toml
    from .results import write_atomic

    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "fit.json", json.dumps(fit, indent=2, allow_nan=True))
    fitted = config_from_dict(_merge(spec.base, {"model": {"kind": spec.model},
                                                 "material": dict(zip(spec.parameters, map(float, x)))}))
    write_atomic(out / "fitted.toml", to_toml(fitted))
    fig, axes = plt.subplots(1, len(spec.curves), figsize=(5.5 * len(spec.curves), 4.2), squeeze=False)
    for ax, c in zip(axes[0], spec.curves):
        ax.plot(c.T, c.y, "o", ms=3, label="measured")
        ax.plot(c.T, _model_curve(spec, spec.start, c), "--", c="0.6", label="start")
        ax.plot(c.T, _model_curve(spec, x, c), "-", c="C3", label="fitted")
        ax.set_xlabel("temperature (°C)")
        ax.set_ylabel("force (N)" if c.column == "force" else "stroke (%)")
        ax.set_title(f"{Path(c.file).name} ({c.mode})", fontsize=9)
        ax.legend()
    fig.suptitle(f"{spec.name}: " + ", ".join(f"{k} = {p['value']:.4g} ± {p['std']:.2g}"
                                              for k, p in fit["parameters"].items()), fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fit.png", dpi=110)
    plt.close(fig)
