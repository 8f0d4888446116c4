"""Run configuration: frozen, validated dataclasses loaded from TOML.

Units everywhere: mm, N, MPa, °C, and degrees for angles. Input is validated here, where it
enters; nothing deeper re-checks. Every error names the key, its value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

__all__ = [
    "ConfigError",
    "Config",
    "Fiber",
    "Geometry",
    "Twist",
    "Material",
    "Core",
    "Loading",
    "Mesh",
    "Solver",
    "Output",
    "load_config",
    "config_warnings",
    "config_from_dict",
    "default_config",
    "default_toml",
    "to_dict",
    "to_toml",
]


class ConfigError(ValueError):
    """Invalid input: carries the dotted key, the offending value and what is allowed."""

    def __init__(self, key: str, value: Any, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key} = {value!r}: {allowed}")


def _f(default: Any, doc: str, check: tuple | None = None, optional: bool = False) -> Any:
    """A config field with its documentation (units) and its validity rule."""
    meta = {"doc": doc, "check": check, "optional": optional}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


# Validity rules: ("float", lo, hi, lo_open, hi_open) | ("int", lo, hi) | ("choice", options)
# | ("bool",) | ("poly",)  (a list of 3 numbers)
def _real(lo: float = -math.inf, hi: float = math.inf, lo_open=False, hi_open=False):
    return ("float", lo, hi, lo_open, hi_open)


@dataclass(frozen=True)
class Model:
    kind: str = _f("coil", "what is modelled: 'coil' (the TCPA) or 'fiber' (the straight twisted "
                   "precursor fiber, DESIGN §7)", ("choice", ["coil", "fiber"]))


@dataclass(frozen=True)
class Fiber:
    length: float = _f(None, "mm, length of the straight fiber (default 40 r_f)", _real(0, lo_open=True), True)
    end_rotation: str = _f("free", "top end's rotation about the fiber axis: 'free' (torsional "
                           "actuation) or 'fixed' (blocked torque)", ("choice", ["free", "fixed"]))
    layers: int = _f(40, "element layers along the fiber", ("int", 2, 4096))


@dataclass(frozen=True)
class Geometry:
    coil_diameter: float = _f(4.35, "mm, mean coil diameter D (mandrel + fiber diameter)", _real(0, lo_open=True))
    fiber_diameter: float = _f(1.0, "mm, fiber diameter d", _real(0, lo_open=True))
    pitch: float = _f(4.57, "mm, rise per turn p", _real(0, lo_open=True))
    turns: float = _f(5.0, "number of turns N (> 0, may be fractional)", _real(0, 100, lo_open=True))
    handedness: str = _f("right", "coil handedness: 'right' or 'left'", ("choice", ["right", "left"]))

    @property
    def coil_radius(self) -> float:
        """mm, centerline radius R = D / 2."""
        return 0.5 * self.coil_diameter

    @property
    def fiber_radius(self) -> float:
        """mm, r_f = d / 2."""
        return 0.5 * self.fiber_diameter

    @property
    def helix_angle(self) -> float:
        """rad, ψ = atan(p / (π D))."""
        return math.atan(self.pitch / (math.pi * self.coil_diameter))

    @property
    def sign(self) -> int:
        """h = +1 right-handed, -1 left-handed."""
        return 1 if self.handedness == "right" else -1

    @property
    def length(self) -> float:
        """mm, unloaded coil length L0 = N p."""
        return self.turns * self.pitch


@dataclass(frozen=True)
class Twist:
    surface_angle: float = _f(31.0, "degrees, surface twist angle α_f, 0 <= α_f < 90", _real(0, 90, hi_open=True))
    chirality: str = _f("homochiral", "'homochiral' (fiber twist = coil handedness) or 'heterochiral'",
                        ("choice", ["homochiral", "heterochiral"]))
    partitions: int = _f(5, "number of concentric annuli n (equal width r_f / n)", ("int", 1, 200))
    sampling: str = _f("mean", "twist angle per annulus: 'mean' (mid-radius), 'outer' (outer radius) "
                       "or 'continuous' (α(ρ) at each quadrature point)",
                       ("choice", ["mean", "outer", "continuous"]))


MATERIAL_VARIANTS = ["reference", "mat1", "mat2", "mat3", "mat4",
                     "cte_a", "cte_b", "cte_c", "cte_d", "cte_e", "cte_f"]


@dataclass(frozen=True)
class Material:
    preset: str = _f("nylon66", "fiber material preset", ("choice", ["nylon66"]))
    variant: str = _f("reference", "the paper's variants: 'reference' (= mat4), 'mat1'..'mat4' "
                      "(isotropic / anisotropic elasticity and CTE), 'cte_a'..'cte_f' (DESIGN §3.3)",
                      ("choice", MATERIAL_VARIANTS))
    thermal_strain: str = _f("integral", "'integral' (ε = ∫α dT, default) or 'secant' "
                             "(ε = α(T)(T - T_ref) - α(T0)(T0 - T_ref), Abaqus' convention)",
                             ("choice", ["integral", "secant"]))
    thermal_measure: str = _f("stretch", "thermal Green strain: 'stretch' (E_th = ε + ε²/2: a free "
                              "body reaches the stretch 1 + ε exactly), 'linear' (E_th = ε) or "
                              "'gradient' (CalculiX 2.20: ε subtracted from the displacement "
                              "gradient, not objective; for comparisons with CalculiX only)",
                              ("choice", ["stretch", "linear", "gradient"]))
    T_ref: float = _f(None, "°C, reference temperature of the secant CTE (default: loading.T0)",
                      _real(-273.15), optional=True)
    E11_glassy: float = _f(None, "MPa, axial modulus below Tg (preset 2390)", _real(0, lo_open=True), True)
    E11_rubbery: float = _f(None, "MPa, axial modulus above Tg (preset 250)", _real(0, lo_open=True), True)
    E22_glassy: float = _f(None, "MPa, transverse modulus below Tg (preset 1290)", _real(0, lo_open=True), True)
    E22_rubbery: float = _f(None, "MPa, transverse modulus above Tg (preset 75)", _real(0, lo_open=True), True)
    G12_glassy: float = _f(None, "MPa, axial shear modulus below Tg (preset 373)", _real(0, lo_open=True), True)
    G12_rubbery: float = _f(None, "MPa, axial shear modulus above Tg (preset 50)", _real(0, lo_open=True), True)
    nu12: float = _f(None, "Poisson's ratio ν12 = ν13 (preset 0.40)", _real(-1, 0.5, True, True), True)
    nu23: float = _f(None, "Poisson's ratio ν23 (preset 0.40)", _real(-1, 1, True, True), True)
    Tg: float = _f(None, "°C, glass transition temperature of the sigmoid (preset 45)", _real(-273.15), True)
    sigmoid_rate: float = _f(None, "1/°C, sigmoid steepness a (preset 0.1)", _real(0, lo_open=True), True)
    alpha11: list = _f(None, "1/°C, axial CTE polynomial [c2, c1, c0]: α = c2 T² + c1 T + c0 "
                       "(preset [-7.711e-9, -4.941e-7, -7.591e-6])", ("poly",), True)
    alpha22: list = _f(None, "1/°C, radial CTE polynomial [c2, c1, c0] "
                       "(preset [8.288e-9, 9.698e-7, 1.408e-4])", ("poly",), True)
    cte_data_range: list = _f([-150.0, 100.0], "°C, [low, high] temperatures of the data the CTE "
                              "fit rests on; outside it the fit is extrapolated (a warning, not an "
                              "error)", ("range",))


@dataclass(frozen=True)
class Core:
    radius: float = _f(0.0, "mm, radius of an isotropic core (0 = no core), < fiber radius", _real(0))
    material: str = _f("epoxy", "core material preset", ("choice", ["epoxy"]))
    E: float = _f(None, "MPa, core Young's modulus (preset 1000)", _real(0, lo_open=True), True)
    nu: float = _f(None, "core Poisson's ratio (preset 0.35)", _real(-1, 0.5, True, True), True)
    alpha: float = _f(None, "1/°C, core CTE (preset 3.5e-5)", _real(), True)


@dataclass(frozen=True)
class Loading:
    load: float = _f(0.1, "N, axial force P at the reference point: coil: at the bottom end along -z; "
                     "fiber: at the top end along +z (0 = free actuation)",
                     _real(0))
    T0: float = _f(23.0, "°C, initial, stress-free temperature", _real(-273.15, lo_open=True))
    T_end: float = _f(122.0, "°C, final temperature of the heating step", _real(-273.15, lo_open=True))
    temperature_step: float = _f(5.0, "°C, temperature increment of the heating step (> 0)",
                                 _real(0, lo_open=True))
    load_increments: int = _f(4, "increments of the load step", ("int", 1, 1000))
    end: str = _f("paper", "bottom end: 'paper' (rigid, rotation about z fixed) or 'guided' "
                  "(rigid, only z translation free)", ("choice", ["paper", "guided"]))


@dataclass(frozen=True)
class Mesh:
    kind: str = _f("swept", "'swept': structured 20-node hexahedra / 15-node wedges along the fiber; "
                   "'tet': the paper's 10-node tetrahedra (gmsh), the section's arcs in `around` "
                   "divisions, size annulus width / per_annulus, per_turn layers (coil only)",
                   ("choice", ["swept", "tet"]))
    element: str = _f("hex20", "swept mesh elements: 'hex20' (20-node hexahedra, 15-node wedges at the "
                      "centre) or 'hex27' (27-node hexahedra, 18-node wedges; needs integration = "
                      "'full'); docs/verification.md compares them", ("choice", ["hex20", "hex27"]))
    around: int = _f(8, "element divisions around the fiber circumference (multiple of 4)", ("int", 8, 256))
    per_annulus: int = _f(1, "element divisions through each annulus", ("int", 1, 16))
    per_turn: int = _f(8, "element divisions along the fiber per coil turn (8: the validation stroke "
                       "within 0.6 % of the converged value, docs/verification.md)", ("int", 4, 1024))
    orientation: str = _f("point", "material frames at every quadrature point ('point') or one per "
                          "element at its centre ('element', as an Abaqus/CalculiX orientation "
                          "distribution holds them)", ("choice", ["point", "element"]))
    integration: str = _f("reduced", "'full' (hex 3x3x3, wedge 6x3) or 'reduced' (hex 2x2x2, wedge 6x2; "
                          "hex20 only)",
                          ("choice", ["full", "reduced"]))


@dataclass(frozen=True)
class Contact:
    enabled: bool = _f(True, "frictionless penalty self-contact of the coil's fiber surface, so that "
                       "heated turns close up instead of passing through each other (DESIGN §5; "
                       "the straight fiber has none)", ("bool",))
    penalty: float = _f(None, "N/mm³, penalty stiffness ε_N (default penalty_factor × E_min(T0) / h: "
                        "E_min the fiber's smallest Young's modulus at T0, h the median outer-face "
                        "size)", _real(0, lo_open=True), True)
    penalty_factor: float = _f(1.0, "multiplies E_min(T0) / h in the default penalty; the penetration "
                               "at pressure p is about p h / (factor E_min)", _real(0, lo_open=True))
    friction: float = _f(0.0, "Coulomb friction coefficient; only 0 (frictionless) is implemented",
                         _real(0))
    exclusion: float = _f(None, "mm of fiber arc length within which two surface points never pair "
                          "(default 3 d: a face does not contact its own neighbours)",
                          _real(0, lo_open=True), True)
    search: float = _f(None, "mm, gap below which surface pairs are searched and enter the sparse "
                       "pattern (default d / 4)", _real(0, lo_open=True), True)
    smoothing: float = _f(None, "mm, δ: the penalty law's kink at zero gap is rounded over ±δ "
                          "(pressure ε_N δ / 4 at contact; default 1e-3 d)", _real(0, lo_open=True), True)


@dataclass(frozen=True)
class Solver:
    max_iterations: int = _f(20, "Newton iterations per increment before a cut-back", ("int", 1, 500))
    rtol: float = _f(1e-8, "residual tolerance relative to the increment's first residual",
                     _real(0, 1, True, True))
    atol: float = _f(1e-9, "N, absolute residual tolerance", _real(0, lo_open=True))
    utol: float = _f(1e-7, "mm, tolerance on the largest Newton correction", _real(0, lo_open=True))
    line_search: bool = _f(True, "backtracking line search (residual norm or energy decrease)", ("bool",))
    refactor_ratio: float = _f(0.3, "reuse the factorised tangent while each iteration cuts the residual "
                               "below this ratio (0 = full Newton, a new tangent every iteration)",
                               _real(0, 1, hi_open=True))
    max_cutbacks: int = _f(8, "halvings of an increment before the run stops", ("int", 0, 30))
    linear_solver: str = _f("pardiso", "'pardiso' (MKL PARDISO, symmetric indefinite), 'mumps' "
                            "(MUMPS, symmetric LDLᵀ; python-mumps) or 'superlu'",
                            ("choice", ["pardiso", "mumps", "superlu"]))


@dataclass(frozen=True)
class Output:
    xdmf: bool = _f(True, "write fields.xdmf (+ .h5) for ParaView", ("bool",))
    plot: bool = _f(True, "write stroke.png", ("bool",))


SECTIONS: dict[str, type] = {
    "model": Model, "fiber": Fiber, "geometry": Geometry, "twist": Twist, "material": Material, "core": Core,
    "loading": Loading, "mesh": Mesh, "contact": Contact, "solver": Solver, "output": Output,
}


@dataclass(frozen=True)
class Config:
    model: Model = field(default_factory=Model)
    fiber: Fiber = field(default_factory=Fiber)
    geometry: Geometry = field(default_factory=Geometry)
    twist: Twist = field(default_factory=Twist)
    material: Material = field(default_factory=Material)
    core: Core = field(default_factory=Core)
    loading: Loading = field(default_factory=Loading)
    mesh: Mesh = field(default_factory=Mesh)
    contact: Contact = field(default_factory=Contact)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)

    @property
    def fiber_twist_sign(self) -> int:
        """s = +1 right-handed fiber twist, -1 left-handed (s = h homochiral, -h heterochiral)."""
        h = self.geometry.sign
        return h if self.twist.chirality == "homochiral" else -h

    def replace(self, **sections: Any) -> "Config":
        return dataclasses.replace(self, **sections)


# ----------------------------------------------------------------------------- validation
def _check_value(key: str, value: Any, check: tuple) -> Any:
    kind = check[0]
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, value, "must be a number")
        value = float(value)
        _, lo, hi, lo_open, hi_open = check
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
        _, lo, hi = check
        if not lo <= value <= hi:
            raise ConfigError(key, value, f"must be an integer from {lo} to {hi}")
        return value
    if kind == "choice":
        if value not in check[1]:
            raise ConfigError(key, value, "must be one of " + ", ".join(repr(c) for c in check[1]))
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(key, value, "must be true or false")
        return value
    if kind == "poly":
        if (not isinstance(value, list) or len(value) != 3
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                       for v in value)):
            raise ConfigError(key, value, "must be a list of 3 finite numbers [c2, c1, c0]")
        return [float(v) for v in value]
    if kind == "range":
        if (not isinstance(value, list) or len(value) != 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                       for v in value) or value[0] >= value[1]):
            raise ConfigError(key, value, "must be a list [low, high] of 2 finite numbers, low < high")
        return [float(v) for v in value]
    raise AssertionError(kind)


def _section(name: str, cls: type, data: Any) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(name, data, "must be a table")
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            raise ConfigError(f"{name}.{key}", data[key],
                              f"unknown key; allowed in [{name}]: " + ", ".join(known))
    values = {}
    for key, value in data.items():
        values[key] = _check_value(f"{name}.{key}", value, known[key].metadata["check"])
    return cls(**values)


def _check_model(cfg: Config) -> None:
    g, core = cfg.geometry, cfg.core
    if cfg.model.kind == "coil":
        _check_coil(g)
    if core.radius >= g.fiber_radius:
        raise ConfigError("core.radius", core.radius, f"must be < fiber radius {g.fiber_radius:g} mm")
    if cfg.contact.friction != 0.0:
        raise ConfigError("contact.friction", cfg.contact.friction,
                          "must be 0: only frictionless contact is implemented")
    ld = cfg.loading
    if ld.T_end == ld.T0:
        raise ConfigError("loading.T_end", ld.T_end, f"must differ from loading.T0 = {ld.T0:g}")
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
    # the positive-definiteness of the material is checked where the material is built
    from .materials import check_material  # local import: materials sits above config

    check_material(cfg)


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


def config_from_dict(data: dict) -> Config:
    """Validate a parsed TOML document and build the Config."""
    if not isinstance(data, dict):
        raise ConfigError("<file>", data, "must be a TOML document")
    for name in data:
        if name not in SECTIONS:
            raise ConfigError(name, data[name], "unknown section; allowed: " + ", ".join(SECTIONS))
    sections = {name: _section(name, cls, data.get(name, {})) for name, cls in SECTIONS.items()}
    cfg = Config(**sections)
    _check_model(cfg)
    return cfg


def load_config(path: str | Path) -> Config:
    """Read a TOML file into a validated Config."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError("<file>", str(path), f"cannot be read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("<file>", str(path), f"is not valid TOML ({exc})") from None
    return config_from_dict(data)


def config_warnings(cfg: Config) -> list[str]:
    """Valid but noteworthy inputs, one line each."""
    out = []
    lo, hi = cfg.material.cte_data_range
    for key in ("T0", "T_end"):
        T = getattr(cfg.loading, key)
        if not lo <= T <= hi:
            out.append(f"loading.{key} = {T:g} °C is outside the CTE fit's data range "
                       f"[{lo:g}, {hi:g}] °C: the fit is extrapolated there")
    return out


def default_config() -> Config:
    return Config()


def to_dict(cfg: Config) -> dict:
    """Plain dict of every set value (optional fields left unset are omitted)."""
    out: dict = {}
    for name in SECTIONS:
        sec = getattr(cfg, name)
        out[name] = {f.name: getattr(sec, f.name) for f in fields(sec) if getattr(sec, f.name) is not None}
    return out


def _toml_value(v: Any) -> str:
    import tomli_w

    return tomli_w.dumps({"x": v}).split("=", 1)[1].strip()


def to_toml(cfg: Config, comments: bool = True) -> str:
    """The config as TOML; with comments, each key carries its documentation and units and the
    unset optional keys are shown commented out."""
    lines: list[str] = []
    for name in SECTIONS:
        sec = getattr(cfg, name)
        lines.append(f"[{name}]")
        for f in fields(sec):
            value = getattr(sec, f.name)
            doc = f.metadata["doc"]
            if value is None:
                if comments:
                    lines.append(f"# {f.name} = ...  # {doc}")
                continue
            entry = f"{f.name} = {_toml_value(value)}"
            lines.append(f"{entry:<28} # {doc}" if comments else entry)
        lines.append("")
    return "\n".join(lines)


def default_toml() -> str:
    head = ("# tcpa configuration (units: mm, N, MPa, °C, degrees).\n"
            "# The built-in default is the paper's validation coil.\n\n")
    return head + to_toml(default_config())
