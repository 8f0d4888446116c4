"""Validity rules of the config: one value rule per field, the cross-section checks of a whole
config, and the warnings for valid but noteworthy inputs.

Every refusal is a `ConfigError` naming the dotted key, its value and what is allowed, so that
the TOML loader, the dataclass constructors and `Config.replace` all give the same one line.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import TYPE_CHECKING, Any

from ..materials import core_material, fiber_material

if TYPE_CHECKING:
    from .root import Config
    from .schema import Geometry

__all__ = ["ConfigError", "real", "check_value", "check_fields", "check_config", "check_material",
           "config_warnings"]


class ConfigError(ValueError):
    """Invalid input: carries the dotted key, the offending value and what is allowed.

    Example:
        >>> from tcpa.config import ConfigError
        >>> str(ConfigError("geometry.pitch", -1.0, "must be > 0"))
        'geometry.pitch = -1.0: must be > 0'
    """

    def __init__(self, key: str, value: Any, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key} = {value!r}: {allowed}")


# Value rules: ("float", lo, hi, lo_open, hi_open) | ("int", lo, hi) | ("choice", options)
# | ("bool",) | ("poly",) (a list of 3 numbers) | ("range",) (a list [low, high], low < high)
# | ("float_or", lo, hi, lo_open, hi_open, words) (a number under the float rule, or one of the
# words) | ("table",) (a list of [x, y] pairs of finite numbers, x increasing)
def real(lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False,
         hi_open: bool = False) -> tuple:
    """The rule of a real-valued field: lo <= x <= hi, with either bound open (strict)."""
    return ("float", lo, hi, lo_open, hi_open)


def _numbers(value: Any, n: int) -> bool:
    return (isinstance(value, list) and len(value) == n
            and all(not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
                    for v in value))


def check_value(key: str, value: Any, rule: tuple) -> Any:
    """The value under its rule, normalised (an int given for a float becomes a float, a list
    of numbers a list of floats); raises ConfigError(key, value, allowed) if it breaks the rule."""
    kind = rule[0]
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, value, "must be a number")
        value = float(value)
        _, lo, hi, lo_open, hi_open = rule
        if not math.isfinite(value):
            raise ConfigError(key, value, "must be finite")
        bad_lo = value <= lo if lo_open else value < lo
        bad_hi = value >= hi if hi_open else value > hi
        if bad_lo or bad_hi:
            lo_s = "" if lo == -math.inf else f"{'>' if lo_open else '>='} {lo:g}"
            hi_s = "" if hi == math.inf else f"{'<' if hi_open else '<='} {hi:g}"
            raise ConfigError(key, value, "must be " + " and ".join(s for s in (lo_s, hi_s) if s))
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, value, "must be an integer")
        _, lo, hi = rule
        if not lo <= value <= hi:
            raise ConfigError(key, value, f"must be an integer from {lo} to {hi}")
        return value
    if kind == "choice":
        if value not in rule[1]:
            raise ConfigError(key, value, "must be one of " + ", ".join(repr(c) for c in rule[1]))
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(key, value, "must be true or false")
        return value
    if kind == "poly":
        if not _numbers(value, 3):
            raise ConfigError(key, value, "must be a list of 3 finite numbers [c2, c1, c0]")
        return [float(v) for v in value]
    if kind == "float_or":
        if value in rule[5]:
            return value
        if isinstance(value, str):
            raise ConfigError(key, value, "must be a number or one of " + ", ".join(repr(w) for w in rule[5]))
        return check_value(key, value, ("float",) + tuple(rule[1:5]))
    if kind == "material_table":
        return read_material_table(key, value)
    if kind == "table":
        if not isinstance(value, list) or len(value) < 2 or not all(_numbers(r, 2) for r in value):
            raise ConfigError(key, value, "must be a list of at least 2 [x, y] pairs of finite numbers")
        xs = [float(r[0]) for r in value]
        for i in range(1, len(xs)):
            if xs[i] <= xs[i - 1]:
                raise ConfigError(key, value, f"must have increasing first entries (entry {i}: {xs[i]:g} "
                                  f"after {xs[i - 1]:g})")
        return [[float(a), float(b)] for a, b in value]
    if kind == "range":
        if not _numbers(value, 2) or value[0] >= value[1]:
            raise ConfigError(key, value, "must be a list [low, high] of 2 finite numbers, low < high")
        return [float(v) for v in value]
    raise AssertionError(kind)


_TABLE_UNITS = {  # column: {unit: factor to MPa, °C or 1/°C}
    "T": {"°C": 1.0, "C": 1.0, "degC": 1.0},
    "E11": {"MPa": 1.0, "GPa": 1e3}, "E22": {"MPa": 1.0, "GPa": 1e3}, "G12": {"MPa": 1.0, "GPa": 1e3},
    "nu12": {"": 1.0, "-": 1.0}, "nu23": {"": 1.0, "-": 1.0},
    "alpha11": {"1/°C": 1.0, "1/K": 1.0, "1/C": 1.0, "ppm/K": 1e-6, "ppm/°C": 1e-6},
    "alpha22": {"1/°C": 1.0, "1/K": 1.0, "1/C": 1.0, "ppm/K": 1e-6, "ppm/°C": 1e-6}}


def read_material_table(key: str, value: Any) -> dict:
    """A material table as {column: [values]} in MPa, °C and 1/°C: from a CSV file (a path;
    header 'name (unit)') or an inline table (a resolved config's). ConfigError naming the file,
    row and column of what is wrong."""
    import csv

    if isinstance(value, dict):
        src, rows = key, None
        cols = {k: v for k, v in value.items()}
    elif isinstance(value, str):
        src = value
        try:
            with open(value, newline="") as fh:
                rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
        except OSError as exc:
            raise ConfigError(key, value, f"must be a readable CSV file ({exc.strerror})") from None
        except ValueError as exc:  # a NUL in the path, or not text (UnicodeDecodeError)
            raise ConfigError(key, value, f"must be a readable CSV file ({exc})") from None
        if len(rows) < 3:
            raise ConfigError(key, value, "needs a header and at least 2 rows")
        cols, names = {}, []
        for j, head in enumerate(rows[0]):
            name, _, unit = head.strip().partition("(")
            name, unit = name.strip(), unit.rstrip(") ").strip()
            if name not in _TABLE_UNITS:
                raise ConfigError(key, value, f"column {j + 1} '{head.strip()}': unknown; allowed: "
                                  + ", ".join(_TABLE_UNITS))
            if unit not in _TABLE_UNITS[name]:
                raise ConfigError(key, value, f"column {name}: unit '{unit}' unknown; allowed: "
                                  + ", ".join(repr(u) for u in _TABLE_UNITS[name]))
            names.append((name, _TABLE_UNITS[name][unit]))
        for name, _ in names:
            cols[name] = []
        for i, r in enumerate(rows[1:], start=2):
            if len(r) != len(names):
                raise ConfigError(key, value, f"row {i}: {len(r)} values, the header has {len(names)}")
            for (name, factor), cell in zip(names, r):
                try:
                    x = float(cell)
                except ValueError:
                    raise ConfigError(key, value, f"row {i}, column {name}: '{cell.strip()}' is not a number") from None
                if not math.isfinite(x):
                    raise ConfigError(key, value, f"row {i}, column {name}: must be finite")
                cols[name].append(x * factor)
    else:
        raise ConfigError(key, value, "must be a CSV file's path")
    if "T" not in cols:
        raise ConfigError(key, src, "has no column T (°C)")
    extra = [c for c in cols if c not in _TABLE_UNITS]
    if extra or len(cols) < 2:
        raise ConfigError(key, src, "needs T and at least one of " + ", ".join(c for c in _TABLE_UNITS if c != "T"))
    n = len(cols["T"])
    if any(len(v) != n for v in cols.values()) or n < 2:
        raise ConfigError(key, src, "every column needs the same number (>= 2) of values")
    T = [float(t) for t in cols["T"]]
    row = (lambda i: f"row {i + 2}") if rows is not None else (lambda i: f"entry {i}")
    for i in range(1, n):
        if T[i] <= T[i - 1]:
            raise ConfigError(key, src, f"{row(i)}: T = {T[i]:g} must increase (after {T[i - 1]:g})")
    for c in ("E11", "E22", "G12"):
        for i, x in enumerate(cols.get(c, [])):
            if x <= 0:
                raise ConfigError(key, src, f"{row(i)}, column {c}: {x:g} must be > 0")
    return {c: [float(x) for x in v] for c, v in cols.items()}


def check_fields(section: Any) -> None:
    """Apply each field's rule to a section dataclass and store the normalised values (an
    optional field may be None: unset, resolved later)."""
    for f in fields(section):
        value = getattr(section, f.name)
        if value is None and f.metadata["optional"]:
            continue
        checked = check_value(f"{section.section_name}.{f.name}", value, f.metadata["check"])
        if checked is not value:
            object.__setattr__(section, f.name, checked)  # frozen: normalise in place


def check_config(cfg: Config) -> None:
    """The rules that tie sections together (geometry, mesh, loading, contact, material)."""
    g, core = cfg.geometry, cfg.core
    if cfg.model.kind in ("coil", "periodic"):
        _check_coil(g)
    if cfg.model.kind == "periodic":
        _check_periodic(cfg)
    if core.radius >= g.fiber_radius:
        raise ConfigError("core.radius", core.radius, f"must be < fiber radius {g.fiber_radius:g} mm")
    if cfg.contact.friction != 0.0 and cfg.model.kind == "periodic":
        raise ConfigError("contact.friction", cfg.contact.friction,
                          "must be 0 with model.kind = 'periodic' (the cell's contact with its "
                          "images is frictionless)")
    ld = cfg.loading
    if ld.T_end == ld.T0:
        raise ConfigError("loading.T_end", ld.T_end, f"must differ from loading.T0 = {ld.T0:g}")
    if ld.mode == "isometric" and ld.load != 0.0:
        raise ConfigError("loading.load", ld.load, "must be 0 with loading.mode = 'isometric' (the end "
                          "is held at its length and the force computed; set loading.prestrain)")
    if ld.mode == "isotonic" and ld.prestrain != 0.0:
        raise ConfigError("loading.prestrain", ld.prestrain, "must be 0 with loading.mode = 'isotonic' "
                          "(the load sets the length; use loading.mode = 'isometric')")
    if cfg.mesh.kind == "tet" and cfg.model.kind != "coil":
        raise ConfigError("mesh.kind", cfg.mesh.kind, "'tet' is available for model.kind = 'coil' only")
    if cfg.mesh.kind == "tet" and (cfg.geometry.turns * 4) % 1:
        raise ConfigError("geometry.turns", cfg.geometry.turns,
                          "must be a multiple of 0.25 with mesh.kind = 'tet' (quarter-turn extrusions)")
    if cfg.mesh.element == "hex27" and cfg.mesh.kind != "swept":
        raise ConfigError("mesh.element", cfg.mesh.element, "'hex27' is a swept-mesh element; "
                          "mesh.kind = 'tet' has 10-node tetrahedra only")
    if cfg.mesh.element == "hex27" and cfg.mesh.integration != "full":
        raise ConfigError("mesh.integration", cfg.mesh.integration,
                          "must be 'full' with mesh.element = 'hex27' (2x2x2 Gauss points leave the "
                          "27-node hexahedron with spurious zero-energy modes)")
    if cfg.mesh.around % 4:
        raise ConfigError("mesh.around", cfg.mesh.around, "must be a multiple of 4 (>= 8)")
    dr = cfg.drive
    if dr.waveform == "table" and dr.table is None:
        raise ConfigError("drive.table", None, "needed with drive.waveform = 'table': [[time s, value], ...]")
    if dr.table is not None and dr.table[0][0] < 0:
        raise ConfigError("drive.table[0]", dr.table[0], "its time must be >= 0 s")
    if dr.table is not None and any(v < 0 for _, v in dr.table):
        raise ConfigError("drive.table", dr.table, "its values (A, V or W) must be >= 0")
    if dr.beta < 0 and 1.0 + dr.beta * (max(ld.T0, ld.T_end) - ld.T0) <= 0:
        raise ConfigError("drive.beta", dr.beta, f"makes R(T) <= 0 below loading.T_end = {ld.T_end:g} °C")
    m = cfg.material
    if m.preset == "choy1984":
        for k in ("E11_glassy", "E11_rubbery", "E22_glassy", "E22_rubbery", "G12_glassy", "G12_rubbery",
                  "nu12", "nu23", "Tg", "sigmoid_rate"):
            if getattr(m, k) is not None:
                raise ConfigError(f"material.{k}", getattr(m, k), "has no meaning with material.preset = "
                                  "'choy1984' (tabulated compliances): use a material.table column")
        if m.variant in ("mat1", "mat2", "mat3"):
            raise ConfigError("material.variant", m.variant, "needs the sigmoid law of material.preset = "
                              "'nylon66'")
    check_material(cfg)


def _check_periodic(cfg: Config) -> None:
    """What a screw-periodic cell has no meaning for."""
    if cfg.loading.end != "paper":
        raise ConfigError("loading.end", cfg.loading.end, "has no meaning for model.kind = 'periodic' "
                          "(the cell has no end; its rotation about the coil axis is held): leave it "
                          "'paper'")
    if cfg.mesh.kind != "swept":
        raise ConfigError("mesh.kind", cfg.mesh.kind, "must be 'swept' with model.kind = 'periodic' "
                          "(the cell's end faces must match node to node)")


def _check_coil(g: Geometry) -> None:
    if g.fiber_diameter >= g.coil_diameter:
        raise ConfigError("geometry.fiber_diameter", g.fiber_diameter,
                          f"must be < geometry.coil_diameter = {g.coil_diameter:g} (else the tube "
                          "self-intersects)")
    closed = g.fiber_diameter / math.cos(g.helix_angle)
    if g.pitch <= closed:
        raise ConfigError("geometry.pitch", g.pitch,
                          f"must be > d / cos ψ = {closed:.4g} mm so that the turns do not overlap "
                          "in the unloaded coil")


def check_material(cfg: Config) -> None:
    """Refuse elastic constants whose stiffness is not positive definite at some temperature of
    the run: on the 1 °C grid from T0 to T_end, at T_end and at the glassy / rubbery limits
    (Tg ∓ 1000 °C), naming the first such temperature; the core's at T0 when there is a core.

    The grid is not scanned point by point. E11, E22 and G12 share one glass-transition
    fraction ξ(T) (`tcpa.materials.fiber_material`), and under the value rules (moduli > 0,
    -1 < ν23 < 1) the stiffness is positive definite iff E22/E11 < (1 - ν23) / (2 ν12²); E22/E11
    is a linear-fractional, hence monotone, function of ξ, which is monotone in T. So the failing
    grid points, if any, are a prefix or a suffix of the grid: both ends are checked and the first
    failure is found by bisection. The cost is independent of the temperature range.
    """
    fib = fiber_material(cfg)
    lo, hi = sorted((cfg.loading.T0, cfg.loading.T_end))
    if cfg.material.preset != "nylon66" or cfg.material.table is not None:
        _check_tabulated(cfg, fib, lo, hi)
        return
    n = max(math.ceil(hi - lo), 0)
    step = (lo + 1.0) - lo

    def grid(k: int) -> float:  # the k-th of np.arange(lo, hi, 1.0), as numpy computes it
        return lo if k == 0 else lo + 1.0 if k == 1 else lo + k * step

    def failure(T: float) -> ValueError | None:
        try:
            fib.stiffness(T)
        except ValueError as exc:
            return exc
        return None

    first = None
    if n and failure(lo):
        first = lo
    elif n > 1 and failure(grid(n - 1)):
        ok, bad = 0, n - 1
        while bad - ok > 1:
            mid = (ok + bad) // 2
            ok, bad = (ok, mid) if failure(grid(mid)) else (mid, bad)
        first = grid(bad)
    else:
        first = next((T for T in (hi, fib.E11.Tg - 1e3, fib.E11.Tg + 1e3) if failure(T)), None)
    if first is not None:
        raise ConfigError("material", f"nu12={fib.nu12:g}, nu23={fib.nu23:g} at T={first:.0f} °C",
                          "elastic constants must give a positive-definite stiffness "
                          f"({failure(first)})") from None
    _check_core(cfg)


def _check_core(cfg: Config) -> None:
    """The core's stiffness positive definite (when there is a core)."""
    if cfg.core.radius > 0:
        try:
            core_material(cfg).stiffness(cfg.loading.T0)
        except ValueError as exc:
            raise ConfigError("core", cfg.core, f"positive-definite stiffness required ({exc})") from None


def _check_tabulated(cfg: Config, fib, lo: float, hi: float) -> None:
    """A tabulated law, point by point: the run's 1 °C grid and its ends, and the table's own
    temperatures within the run; the first failure names the nearest table row."""
    import numpy as np

    grid = sorted(set(np.arange(lo, hi, 1.0).tolist() + [hi]))
    table = cfg.material.table
    if table is not None:
        grid = sorted(set(grid) | {t for t in table["T"] if lo <= t <= hi})
    for T in grid:
        try:
            fib.stiffness(T)
        except ValueError as exc:
            if table is not None:
                i = int(np.argmin(np.abs(np.array(table["T"]) - T)))
                raise ConfigError("material.table", f"row {i + 2} (T = {table['T'][i]:g} °C)",
                                  f"its stiffness is not positive definite near {T:g} °C ({exc})") from None
            raise ConfigError("material", f"{cfg.material.preset} at T={T:.0f} °C",
                              f"elastic constants must give a positive-definite stiffness ({exc})") from None
    _check_core(cfg)


def config_warnings(cfg: Config) -> list[str]:
    """Valid but noteworthy inputs, one line each (temperatures outside the CTE fit's data).

    Example:
        >>> from tcpa.config import Config, config_warnings
        >>> config_warnings(Config.default().replace(**{"loading.T_end": 150.0}))[0][:30]
        'loading.T_end = 150 °C is outs'
    """
    out = []
    if cfg.material.preset == "choy1984":
        for key in ("T0", "T_end"):
            T = getattr(cfg.loading, key)
            if not -40.0 <= T <= 150.0:
                out.append(f"loading.{key} = {T:g} °C is outside Choy's data [-40, 150] °C "
                           "(material.preset = 'choy1984'): the compliances are extrapolated there")
    lo, hi = cfg.material.cte_data_range
    for key in ("T0", "T_end"):
        T = getattr(cfg.loading, key)
        if not lo <= T <= hi:
            out.append(f"loading.{key} = {T:g} °C is outside the CTE fit's data range "
                       f"[{lo:g}, {hi:g}] °C: the fit is extrapolated there")
    return out
