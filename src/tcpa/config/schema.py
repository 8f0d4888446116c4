"""The config schema: one frozen dataclass per TOML section, each field with its documentation
(units: mm, N, MPa, °C, degrees) and its value rule, applied on construction. A field whose
default is None is optional: unset, its value is derived (`tcpa.config.resolve`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .validation import check_fields, real

__all__ = ["Model", "Fiber", "Geometry", "Twist", "Material", "Core", "Loading", "Mesh", "Contact",
           "Solver", "Output", "Periodic", "Drive", "SECTIONS", "MATERIAL_VARIANTS"]


def _f(default: Any, doc: str, rule: tuple) -> Any:
    """A config field with its documentation (units) and its value rule; optional if None."""
    meta = {"doc": doc, "check": rule, "optional": default is None}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


class _Section:
    """A TOML section: construction applies every field's rule (ConfigError naming
    `section_name.field`) and normalises ints given for floats and lists of numbers to floats."""

    section_name = ""  # the TOML table name; a plain class attribute, not a field

    def __post_init__(self) -> None:
        check_fields(self)


_POSITIVE, _KELVIN0 = real(0, lo_open=True), real(-273.15)


@dataclass(frozen=True)
class Model(_Section):
    """[model]: what is modelled."""

    section_name = "model"
    kind: str = _f("coil", "what is modelled: 'coil' (the TCPA), 'fiber' (the straight twisted "
                   "precursor fiber, docs/model.md 'Mechanics') or 'periodic' (a screw-periodic cell "
                   "of an infinitely long coil, docs/model.md 'The helical-periodic cell')",
                   ("choice", ["coil", "fiber", "periodic"]))


@dataclass(frozen=True)
class Fiber(_Section):
    """[fiber]: the straight twisted fiber (model.kind = 'fiber')."""

    section_name = "fiber"
    length: float | None = _f(None, "mm, length of the straight fiber (default 40 r_f)", _POSITIVE)
    end_rotation: str = _f("free", "top end's rotation about the fiber axis: 'free' (torsional "
                           "actuation) or 'fixed' (blocked torque)", ("choice", ["free", "fixed"]))
    layers: int = _f(40, "element layers along the fiber", ("int", 2, 4096))
    periodic: bool = _f(False, "a translation-periodic segment of an infinitely long fiber (its "
                        "ends tied: u_top = R_z(θ) u_bottom + δ e_z, θ the twist, free or held "
                        "by end_rotation) instead of a fiber with clamped and rigid ends", ("bool",))


@dataclass(frozen=True)
class Periodic(_Section):
    """[periodic]: the helical-periodic cell (model.kind = 'periodic')."""

    section_name = "periodic"
    angle: float = _f(45.0, "degrees of coil arc the cell spans (its element layers: per_turn × "
                      "angle / 360, at least one)", real(0, 180, lo_open=True))
    torque_free: bool = _f(False, "free the coil's rotation about its axis (per turn, a second "
                           "global unknown; rotation_deg in the curve) instead of holding it as "
                           "clamped ends do", ("bool",))


@dataclass(frozen=True)
class Geometry(_Section):
    """[geometry]: the coil's shape (mm)."""

    section_name = "geometry"
    coil_diameter: float = _f(4.35, "mm, mean coil diameter D (mandrel + fiber diameter)", _POSITIVE)
    fiber_diameter: float = _f(1.0, "mm, fiber diameter d", _POSITIVE)
    pitch: float = _f(4.57, "mm, rise per turn p", _POSITIVE)
    turns: float = _f(5.0, "number of turns N (> 0, may be fractional)", real(0, 100, lo_open=True))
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
class Twist(_Section):
    """[twist]: the fiber's twist (degrees) and its discretisation in annuli."""

    section_name = "twist"
    surface_angle: float = _f(31.0, "degrees, surface twist angle α_f, 0 <= α_f < 90", real(0, 90, hi_open=True))
    chirality: str = _f("homochiral", "'homochiral' (fiber twist = coil handedness) or 'heterochiral'",
                        ("choice", ["homochiral", "heterochiral"]))
    partitions: int = _f(5, "number of concentric annuli n (equal width r_f / n)", ("int", 1, 200))
    sampling: str = _f("mean", "twist angle per annulus: 'mean' (mid-radius), 'outer' (outer radius) "
                       "or 'continuous' (α(ρ) at each quadrature point)",
                       ("choice", ["mean", "outer", "continuous"]))


MATERIAL_VARIANTS = ["reference", "mat1", "mat2", "mat3", "mat4",
                     "cte_a", "cte_b", "cte_c", "cte_d", "cte_e", "cte_f"]


@dataclass(frozen=True)
class Material(_Section):
    """[material]: the fiber material (MPa, °C, 1/°C); unset constants come from the preset."""

    section_name = "material"
    preset: str = _f("nylon66", "fiber material preset: 'nylon66' (the paper's sigmoid law, Tables 1-2) or "
                     "'choy1984' (oriented dry nylon 6,6's measured compliances, -40 to 150 °C; the "
                     "paper's CTE; docs/model.md 'Material law')", ("choice", ["nylon66", "choy1984"]))
    table: dict | None = _f(None, "a material table: a CSV file (columns T and any of E11, E22, G12, nu12, "
                            "nu23, alpha11, alpha22, units in the header, e.g. 'E11 (MPa)'; a path relative "
                            "to the config file) whose columns override the preset, interpolated "
                            "monotonically (moduli in log); read into the config", ("material_table",))
    variant: str = _f("reference", "the paper's variants: 'reference' (= mat4), 'mat1'..'mat4' "
                      "(isotropic / anisotropic elasticity and CTE), 'cte_a'..'cte_f' (docs/model.md "
                      "'Material law')",
                      ("choice", MATERIAL_VARIANTS))
    thermal_strain: str = _f("integral", "'integral' (ε = ∫α dT, default) or 'secant' "
                             "(ε = α(T)(T - T_ref) - α(T0)(T0 - T_ref), Abaqus' convention)",
                             ("choice", ["integral", "secant"]))
    thermal_measure: str = _f("stretch", "thermal Green strain: 'stretch' (E_th = ε + ε²/2: a free "
                              "body reaches the stretch 1 + ε exactly), 'linear' (E_th = ε) or "
                              "'gradient' (CalculiX 2.20: ε subtracted from the displacement "
                              "gradient, not objective; for comparisons with CalculiX only)",
                              ("choice", ["stretch", "linear", "gradient"]))
    T_ref: float | None = _f(None, "°C, reference temperature of the secant CTE (default: loading.T0)",
                             _KELVIN0)
    E11_glassy: float | None = _f(None, "MPa, axial modulus below Tg (preset 2390)", _POSITIVE)
    E11_rubbery: float | None = _f(None, "MPa, axial modulus above Tg (preset 250)", _POSITIVE)
    E22_glassy: float | None = _f(None, "MPa, transverse modulus below Tg (preset 1290)", _POSITIVE)
    E22_rubbery: float | None = _f(None, "MPa, transverse modulus above Tg (preset 75)", _POSITIVE)
    G12_glassy: float | None = _f(None, "MPa, axial shear modulus below Tg (preset 373)", _POSITIVE)
    G12_rubbery: float | None = _f(None, "MPa, axial shear modulus above Tg (preset 50)", _POSITIVE)
    nu12: float | None = _f(None, "Poisson's ratio ν12 = ν13 (preset 0.40)", real(-1, 0.5, True, True))
    nu23: float | None = _f(None, "Poisson's ratio ν23 (preset 0.40)", real(-1, 1, True, True))
    Tg: float | None = _f(None, "°C, glass transition temperature of the sigmoid (preset 45)", _KELVIN0)
    sigmoid_rate: float | None = _f(None, "1/°C, sigmoid steepness a (preset 0.1)", _POSITIVE)
    alpha11: list[float] | None = _f(None, "1/°C, axial CTE polynomial [c2, c1, c0]: α = c2 T² + c1 T "
                                     "+ c0 (preset [-7.711e-9, -4.941e-7, -7.591e-6])", ("poly",))
    alpha22: list[float] | None = _f(None, "1/°C, radial CTE polynomial [c2, c1, c0] "
                                     "(preset [8.288e-9, 9.698e-7, 1.408e-4])", ("poly",))
    cte_scale: float | None = _f(None, "multiplies both expansivities α11 and α22 (unset: 1; a calibration "
                                 "parameter, tcpa calibrate)", _POSITIVE)
    density: float | None = _f(None, "kg/m³, fiber density for the specific work (preset 1140, "
                               "nylon 6,6: docs/model.md 'Load modes')", _POSITIVE)
    cte_data_range: list[float] = _f([-150.0, 100.0], "°C, [low, high] temperatures of the data the "
                                     "CTE fit rests on; outside it the fit is extrapolated (a "
                                     "warning, not an error)", ("range",))


@dataclass(frozen=True)
class Core(_Section):
    """[core]: an optional isotropic core (mm, MPa, 1/°C); unset constants from the preset."""

    section_name = "core"
    radius: float = _f(0.0, "mm, radius of an isotropic core (0 = no core), < fiber radius", real(0))
    material: str = _f("epoxy", "core material preset", ("choice", ["epoxy"]))
    E: float | None = _f(None, "MPa, core Young's modulus (preset 1000)", _POSITIVE)
    nu: float | None = _f(None, "core Poisson's ratio (preset 0.35)", real(-1, 0.5, True, True))
    alpha: float | None = _f(None, "1/°C, core CTE (preset 3.5e-5)", real())


@dataclass(frozen=True)
class Loading(_Section):
    """[loading]: the test: the load step (N, or the end's prestrain), the heating step (°C) and,
    with cycle, the cooling step."""

    section_name = "loading"
    mode: str = _f("isotonic", "'isotonic': the load hangs from the end at T0, then heating; "
                   "'isometric': the end is pulled by `prestrain` at T0, then held at that length "
                   "while heated (the force is computed; docs/model.md 'Load modes')",
                   ("choice", ["isotonic", "isometric"]))
    load: float = _f(0.1, "N, axial force P at the reference point: coil: at the bottom end along -z; "
                     "fiber: at the top end along +z (0 = free actuation; isotonic only)", real(0))
    prestrain: float = _f(0.0, "isometric: the end's pull at T0 as a fraction of the initial length "
                          "(0 = held at its free length), 0 <= prestrain < 1", real(0, 1, hi_open=True))
    cycle: bool = _f(False, "add a cooling step back to T0 in the heating step's increments", ("bool",))
    T0: float = _f(23.0, "°C, initial, stress-free temperature", real(-273.15, lo_open=True))
    T_end: float = _f(122.0, "°C, final temperature of the heating step", real(-273.15, lo_open=True))
    temperature_step: float = _f(5.0, "°C, temperature increment of the heating step (> 0)", _POSITIVE)
    load_increments: int = _f(4, "increments of the load step", ("int", 1, 1000))
    end: str = _f("paper", "bottom end: 'paper' (rigid, rotation about z fixed) or 'guided' "
                  "(rigid, only z translation free)", ("choice", ["paper", "guided"]))


@dataclass(frozen=True)
class Mesh(_Section):
    """[mesh]: element type and divisions."""

    section_name = "mesh"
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
                          "hex20 only)", ("choice", ["full", "reduced"]))


@dataclass(frozen=True)
class Contact(_Section):
    """[contact]: the coil's penalty self-contact (N, mm)."""

    section_name = "contact"
    enabled: bool = _f(True, "frictionless penalty self-contact of the coil's fiber surface, so that "
                       "heated turns close up instead of passing through each other (docs/model.md "
                       "'Contact between turns'; "
                       "the straight fiber has none)", ("bool",))
    penalty: float | None = _f(None, "N/mm³, penalty stiffness ε_N (default penalty_factor × E_min(T0) "
                               "/ h: E_min the fiber's smallest Young's modulus at T0, h the median "
                               "outer-face size)", _POSITIVE)
    penalty_factor: float = _f(1.0, "multiplies E_min(T0) / h in the default penalty; the penetration "
                               "at pressure p is about p h / (factor E_min)", _POSITIVE)
    friction: float = _f(0.0, "Coulomb friction coefficient μ between turns (0: frictionless, the "
                         "paper's); regularised stick/slip with the tangential penalty ε_T = ε_N "
                         "(docs/model.md 'Friction'); the coil only, not the periodic cell", real(0))
    exclusion: float | None = _f(None, "mm of fiber arc length within which two surface points never "
                                 "pair (default 3 d: a face does not contact its own neighbours)", _POSITIVE)
    search: float | None = _f(None, "mm, gap below which surface pairs are searched and enter the "
                              "sparse pattern (default d / 4)", _POSITIVE)
    smoothing: float | None = _f(None, "mm, δ: the penalty law's kink at zero gap is rounded over ±δ "
                                 "(pressure ε_N δ / 4 at contact; default 1e-3 d)", _POSITIVE)


@dataclass(frozen=True)
class Solver(_Section):
    """[solver]: Newton iteration and linear solver options (N, mm)."""

    section_name = "solver"
    max_iterations: int = _f(20, "Newton iterations per increment before a cut-back (up to twice as "
                             "many while the residual is still falling, steadily or unevenly: "
                             "docs/model.md 'Solution procedure')", ("int", 1, 500))
    rtol: float = _f(1e-6, "residual tolerance relative to the increment's first residual",
                     real(0, 1, True, True))
    atol: float = _f(1e-9, "N, absolute residual tolerance", _POSITIVE)
    utol: float = _f(1e-5, "mm, tolerance on the largest Newton correction", _POSITIVE)
    line_search: bool = _f(True, "backtracking line search (residual norm or energy decrease)", ("bool",))
    refactor_ratio: float = _f(0.3, "reuse the factorised tangent while each iteration cuts the residual "
                               "below this ratio (0 = full Newton, a new tangent every iteration)",
                               real(0, 1, hi_open=True))
    krylov_iterations: int = _f(15, "where a new tangent is needed within an increment, first solve "
                                "with it by GMRES preconditioned by the increment's factorised one, "
                                "up to this many iterations (one linear solve each), and factorise "
                                "only where that fails (0 = always factorise)", ("int", 0, 200))
    krylov_min_gflop: float = _f(0.0, "GFlop: use krylov_iterations only where a factorisation costs at "
                                 "least this (PARDISO's count; 0 = wherever: the default mesh's is "
                                 "6.1, 10.6 once its turns touch, and GMRES saved about 10 % and "
                                 "26 % of those runs, docs/model.md)", real(0))
    indefinite_shift: float = _f(1e-4, "where a symmetric tangent's factors have negative eigenvalues "
                                 "(an increment's start on a closing coil), factorise K + σ diag|K| "
                                 "instead, σ this and then tenfold up to 1 until they have none "
                                 "(0 = never; PARDISO only: docs/model.md 'Solution procedure')",
                                 real(0, 1))
    max_cutbacks: int = _f(8, "halvings of an increment before the run stops", ("int", 0, 30))
    stagnation_rtol: float = _f(1e-4, "accept an increment whose Newton iterations stall (the "
                                "iteration limit or a two-state cycle, e.g. a contact point on a face "
                                "edge) once the residual is below this × the rms element nodal force, "
                                "instead of cutting it back (0 = never; docs/model.md 'Solution "
                                "procedure')", real(0, 1))
    linear_solver: str = _f("pardiso", "'pardiso' (MKL PARDISO, symmetric indefinite), 'mumps' "
                            "(MUMPS, symmetric LDLᵀ; python-mumps) or 'superlu'",
                            ("choice", ["pardiso", "mumps", "superlu"]))
    factor_precision: str = _f("auto", "'auto', 'double' or 'single': the precision of PARDISO's factors "
                               "of a symmetric tangent and of their solves; 'auto': single once "
                               "contact couples the turns' pattern, double before, and single for "
                               "the symmetric part of CalculiX's thermal law's tangent (unsymmetric "
                               "tangents, MUMPS and SuperLU: double). Residuals, tangents, GMRES and "
                               "the tolerances are double either way. Single factors cost about 0.6× "
                               "the time and half the memory, but solve a free coil's steps only to "
                               "1e-4–5e-2 of the residual: single throughout made a 20-annulus "
                               "section 1.5–1.6× slower (docs/model.md 'Solution procedure')",
                               ("choice", ["auto", "double", "single"]))

@dataclass(frozen=True)
class Output(_Section):
    """[output]: which files a run writes besides its curves and summary."""

    section_name = "output"
    xdmf: bool = _f(True, "write fields.xdmf (+ .h5) for ParaView", ("bool",))
    plot: bool = _f(True, "write stroke.png", ("bool",))
    render: bool = _f(True, "write coil.png: the coil undeformed and at the last increment, side by "
                      "side, with the material axis on its surface (PyVista, offscreen; a failed "
                      "render only warns; tcpa.render)", ("bool",))


@dataclass(frozen=True)
class Drive(_Section):
    """[drive]: electrical heating in time (`tcpa drive`; docs/drive.md). SI units: A, V, W, Ω,
    s, Hz, W/m²K; temperatures °C. Not part of a run's identity (tcpa run ignores it)."""

    section_name = "drive"
    source: str = _f("power", "what drives the heater: 'current' (A), 'voltage' (V) or 'power' (W)",
                     ("choice", ["current", "voltage", "power"]))
    waveform: str = _f("square", "'constant', 'step' (on until t_off, then off), 'square' (amplitude, "
                       "frequency, duty) or 'table' (time, value pairs, held between them)",
                       ("choice", ["constant", "step", "square", "table"]))
    amplitude: float = _f(0.2, "A, V or W (the source's unit): the drive's on value", real(0))
    frequency: float = _f(0.02, "Hz, the square wave's frequency", _POSITIVE)
    duty: float = _f(0.5, "the square wave's on fraction of each period, in (0, 1)", real(0, 1, True, True))
    duration: float = _f(150.0, "s, how long the drive is simulated", _POSITIVE)
    t_off: float | None = _f(None, "s, when a 'step' drive switches off (default: half the duration)", _POSITIVE)
    table: list | None = _f(None, "[[time s, value], ...] for waveform = 'table' (times increasing; the "
                            "value held from each time to the next)", ("table",))
    R0: float = _f(10.0, "Ω, the heater's resistance at loading.T0", _POSITIVE)
    beta: float = _f(0.0, "1/K, its temperature coefficient: R(T) = R0 (1 + β (T − T0))", real())
    convection: float | str = _f("natural", "W/m²K, the convection coefficient, or 'natural': "
                                 "Churchill–Chu's correlation for a cylinder in still air at the coil's "
                                 "outer diameter (docs/drive.md)", ("float_or", 0, math.inf, True, False, ["natural"]))
    orientation: str = _f("vertical", "the coil axis in the 'natural' correlation: 'vertical' (a hanging "
                          "muscle; Churchill–Chu's vertical surface over the coil's length) or 'horizontal' "
                          "(Churchill–Chu's horizontal cylinder)", ("choice", ["vertical", "horizontal"]))
    T_ambient: float | None = _f(None, "°C, the air's temperature (default loading.T0)", real(-273.15, lo_open=True))
    emissivity: float = _f(0.0, "surface emissivity for radiation to the surroundings at T_ambient "
                           "(0: none)", real(0, 1))
    heat_capacity: float = _f(1700.0, "J/(kg K), the fiber's specific heat (nylon 6,6 about 1.7 kJ/kg K)",
                              _POSITIVE)
    conductivity: float = _f(0.25, "W/(m K), the fiber's thermal conductivity (for the Biot number; "
                             "nylon 6,6 about 0.25)", _POSITIVE)
    heater_mass: float = _f(0.0, "mg, the heater's mass (a silver coating, a wire) heated with the fiber",
                            real(0))
    heater_heat_capacity: float = _f(235.0, "J/(kg K), the heater's specific heat (silver 235)", _POSITIVE)
    sweep_range: list = _f([0.002, 2.0], "Hz, [lowest, highest] frequency of `tcpa drive --sweep`", ("range",))
    sweep_points: int = _f(13, "frequencies of the sweep (log-spaced)", ("int", 3, 200))


SECTIONS: dict[str, type] = {cls.section_name: cls for cls in (
    Model, Fiber, Periodic, Geometry, Twist, Material, Core, Loading, Mesh, Contact, Solver, Output, Drive)}
