"""Independent checks of the 3D model, shared by the tests and the benchmark scripts: the straight
twisted fiber against the exact layered-cylinder solution, and the helical spring against the
classical open-coiled spring formula."""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass

from .analytic import layered_cylinder
from .config import Config, config_from_dict
from .materials import core_material, fiber_material
from .runner import run

__all__ = ["FiberComparison", "fiber_vs_analytic", "SpringComparison", "spring_vs_formula",
           "open_coiled_spring_deflection"]


@dataclass(frozen=True)
class FiberComparison:
    config: Config
    axial_strain: float  #: 3D, between the measuring sections
    twist_rate: float  #: 3D, rad/mm
    torque: float  #: 3D, N·mm (support's moment; non-zero when the rotation is held)
    exact_axial_strain: float
    exact_twist_rate: float
    exact_torque: float
    dof: int
    seconds: float

    @staticmethod
    def _rel(a: float, b: float) -> float:
        return (a - b) / abs(b) if b else math.nan

    @property
    def axial_error(self) -> float:
        return self._rel(self.axial_strain, self.exact_axial_strain)

    @property
    def twist_error(self) -> float:
        return self._rel(self.twist_rate, self.exact_twist_rate)

    @property
    def torque_error(self) -> float:
        return self._rel(self.torque, self.exact_torque)


def fiber_vs_analytic(surface_angle: float, partitions: int = 5, sampling: str = "mean",
                      T_end: float = 28.0, end_rotation: str = "free", load: float = 0.0,
                      layers: int = 20, around: int = 8, integration: str = "reduced",
                      thermal_strain: str = "integral", temperature_step: float = 5.0) -> FiberComparison:
    """Heat a straight fiber (length 40 r_f, d = 1 mm) from 23 °C to T_end in the 3D model and
    compare with the exact linear layered-cylinder solution at T_end."""
    doc = {"model": {"kind": "fiber"}, "fiber": {"layers": layers, "end_rotation": end_rotation},
           "twist": {"surface_angle": surface_angle, "partitions": partitions, "sampling": sampling},
           "material": {"thermal_strain": thermal_strain},
           "loading": {"load": load, "T_end": T_end, "load_increments": 1,
                       "temperature_step": temperature_step},
           "mesh": {"around": around, "integration": integration},
           "output": {"xdmf": False, "plot": False}}
    cfg = config_from_dict(doc)
    with tempfile.TemporaryDirectory() as d:
        res = run(cfg, d, progress=False)
    row = res.table[-1]
    ld, g = cfg.loading, cfg.geometry
    exact = layered_cylinder(fiber_material(cfg), core_material(cfg), T_end, ld.T0, thermal_strain,
                             ld.T0, g.fiber_radius, surface_angle, cfg.fiber_twist_sign, partitions,
                             sampling, cfg.core.radius, axial_force=load,
                             torque=None if end_rotation == "fixed" else 0.0)
    return FiberComparison(cfg, row["axial_strain"], row["twist_rate"], row["torque"],
                           exact.axial_strain, exact.twist_rate, exact.torque,
                           res.summary["mesh"]["dof"], res.summary["timings_s"]["total"])


def open_coiled_spring_deflection(P: float, D: float, d: float, p: float, N: float,
                                  E: float, G: float) -> float:
    """mm, axial deflection of an open-coiled helical spring under an axial force P (N) on its
    axis (Timoshenko): δ = P R² ℓ (cos²ψ / (G J) + sin²ψ / (E I)), ℓ = 2πRN / cos ψ the wire
    length, J = πd⁴/32, I = πd⁴/64, ψ the helix angle."""
    R = 0.5 * D
    psi = math.atan(p / (math.pi * D))
    ell = 2 * math.pi * R * N / math.cos(psi)
    J, I = math.pi * d**4 / 32, math.pi * d**4 / 64
    return P * R**2 * ell * (math.cos(psi) ** 2 / (G * J) + math.sin(psi) ** 2 / (E * I))


@dataclass(frozen=True)
class SpringComparison:
    deflection: float  #: mm, 3D
    formula: float  #: mm
    dof: int

    @property
    def error(self) -> float:
        return (self.deflection - self.formula) / self.formula


def spring_vs_formula(D: float, d: float, p: float, N: float, load: float = 1e-3,
                      around: int = 8, per_turn: int = 16, integration: str = "reduced") -> SpringComparison:
    """Isothermal pull of an untwisted coil (α_f = 0) with a guided end (no end rotation or
    lateral motion) by a small load, against the classical formula with E = E11, G = G12 at T0."""
    doc = {"geometry": {"coil_diameter": D, "fiber_diameter": d, "pitch": p, "turns": N},
           "twist": {"surface_angle": 0.0},
           "loading": {"load": load, "T_end": 23.0 + 1e-9, "load_increments": 1, "end": "guided"},
           "mesh": {"around": around, "per_turn": per_turn, "integration": integration},
           "output": {"xdmf": False, "plot": False}}
    cfg = config_from_dict(doc)
    with tempfile.TemporaryDirectory() as tmp:
        res = run(cfg, tmp, progress=False)
    step1 = [r for r in res.table if r["step"] == 1][-1]
    fib = fiber_material(cfg)
    T0 = cfg.loading.T0
    formula = open_coiled_spring_deflection(load, D, d, p, N, fib.E11(T0), fib.G12(T0))
    return SpringComparison(step1["length"] - cfg.geometry.length, formula, res.summary["mesh"]["dof"])
