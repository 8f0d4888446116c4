"""Material laws: temperature-dependent transversely isotropic nylon 6,6 and isotropic solids.

Everything here lives in the material frame (axis 1 = drawn-fiber axis a1, 2 = a2, 3 = a3 = e_ρ).
Voigt order (11, 22, 33, 23, 13, 12) with engineering shear strains. Units: MPa, °C, 1/°C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CHOY1984",
    "Sigmoid",
    "Polynomial",
    "Tabulated",
    "TransverselyIsotropic",
    "Isotropic",
    "fiber_material",
    "core_material",
    "stiffness_from_compliance",
    "transversely_isotropic_compliance",
    "isotropic_compliance",
]

# Paper Table 1 (moduli, MPa) and Table 2 (CTE fits: values in 1e-5 /°C, T in °C).
NYLON66 = dict(E11_glassy=2390.0, E11_rubbery=250.0, E22_glassy=1290.0, E22_rubbery=75.0,
               G12_glassy=373.0, G12_rubbery=50.0, nu12=0.40, nu23=0.40, Tg=45.0, sigmoid_rate=0.1,
               alpha11=[-7.711e-4 * 1e-5, -4.941e-2 * 1e-5, -0.7591 * 1e-5],
               alpha22=[8.288e-4 * 1e-5, 9.698e-2 * 1e-5, 14.08 * 1e-5],
               density=1140.0)  # kg/m³ (docs/model.md, "Load modes")
EPOXY = dict(E=1000.0, nu=0.35, alpha=3.5e-5)
#: Oriented dry nylon 6,6: compliances (1e-9 Pa⁻¹ = 1e-3 MPa⁻¹; 1 = fiber axis) from C. L. Choy,
#: W. P. Leung, Y. W. Mak, "Mechanical relaxations and moduli of oriented nylon 66 and nylon 6"
#: (1984); S13 = S12, S33 = S22, S66 = S55, S44 = 2 (S22 − S23).
CHOY1984 = dict(T=[-40.0, 40.0, 90.0, 150.0], S11=[0.120, 0.182, 0.278, 0.82], S12=[-0.046, -0.070, -0.115, -0.36],
                S22=[0.212, 0.290, 0.41, 0.97], S23=[-0.106, -0.151, -0.216, -0.54], S55=[0.67, 0.90, 1.15, 3.02])


@dataclass(frozen=True)
class Sigmoid:
    """Glass transition: ξ(T) = 1 / (1 + exp(-a (T - Tg))); X(T) = (X_g - X_r)(1 - ξ) + X_r.

    Tg in °C, a in 1/°C; X in the units of glassy / rubbery (MPa).
    """

    glassy: float
    rubbery: float
    Tg: float
    rate: float

    def __call__(self, T: float) -> float:
        xi = 0.5 * (1.0 + math.tanh(0.5 * self.rate * (T - self.Tg)))  # = 1/(1+exp(-a(T-Tg))), overflow-safe
        return (self.glassy - self.rubbery) * (1.0 - xi) + self.rubbery


@dataclass(frozen=True)
class Polynomial:
    """α(T) = c2 T² + c1 T + c0 (1/°C, T in °C): an instantaneous expansivity."""

    c2: float
    c1: float
    c0: float

    def __call__(self, T: float) -> float:
        return (self.c2 * T + self.c1) * T + self.c0

    def integral(self, T0: float, T: float) -> float:
        """∫_{T0}^{T} α(τ) dτ (dimensionless strain)."""
        F = lambda x: ((self.c2 / 3.0 * x + self.c1 / 2.0) * x + self.c0) * x  # noqa: E731
        return F(T) - F(T0)

    def scaled(self, k: float) -> "Polynomial":
        return Polynomial(k * self.c2, k * self.c1, k * self.c0)


ZERO = Polynomial(0.0, 0.0, 0.0)


class Tabulated:
    """A quantity tabulated against temperature (°C), interpolated monotonically between its
    points and exactly at them: a PCHIP (shape-preserving cubic) of log |x| (log = True: moduli,
    compliances, of one sign) or of x; outside the points extended linearly (in log |x| or x) with
    the end interval's slope. As an expansivity (1/°C) it has the integral of Polynomial."""

    def __init__(self, T, values, log: bool = True):
        from scipy.interpolate import PchipInterpolator

        self.T = np.asarray(T, dtype=float)
        v = np.asarray(values, dtype=float)
        if len(self.T) < 2 or (np.diff(self.T) <= 0).any():
            raise ValueError("Tabulated: temperatures must increase, at least 2")
        self.sign = 1.0
        if log:
            if (v == 0).any() or (np.sign(v) != np.sign(v[0])).any():
                raise ValueError("Tabulated: a log-interpolated quantity must keep one sign, never 0")
            self.sign = float(np.sign(v[0]))
            y = np.log(np.abs(v))
        else:
            y = v
        self.log, self.values, self._y = log, v, y
        self._p = PchipInterpolator(self.T, y, extrapolate=False)
        self._P = self._p.antiderivative()
        self._slopes = ((y[1] - y[0]) / (self.T[1] - self.T[0]), (y[-1] - y[-2]) / (self.T[-1] - self.T[-2]))

    def _inner(self, T: float) -> float:
        lo, hi = self.T[0], self.T[-1]
        if T < lo:
            return float(self._y[0] + self._slopes[0] * (T - lo))
        if T > hi:
            return float(self._y[-1] + self._slopes[1] * (T - hi))
        return float(self._p(T))

    def __call__(self, T: float) -> float:
        y = self._inner(T)
        return self.sign * math.exp(y) if self.log else y

    def integral(self, T0: float, T: float) -> float:
        """∫_{T0}^{T} x(τ) dτ (x an expansivity, interpolated linearly: a strain), exact for the
        interpolant inside the table and its linear extension outside."""
        if self.log:
            raise ValueError("Tabulated.integral: only for a quantity interpolated in x (log = False)")
        return self._F(T) - self._F(T0)

    def _F(self, T: float) -> float:
        lo, hi = self.T[0], self.T[-1]
        inner = float(self._P(min(max(T, lo), hi)))
        if T < lo:
            d = T - lo
            inner += self._y[0] * d + 0.5 * self._slopes[0] * d * d
        elif T > hi:
            d = T - hi
            inner += self._y[-1] * d + 0.5 * self._slopes[1] * d * d
        return inner

    def scaled(self, k: float) -> "Tabulated":
        return Tabulated(self.T, k * self.values, self.log and k != 0)


def thermal_strain(alpha: Polynomial, T: float, T0: float, convention: str, T_ref: float) -> float:
    """Free thermal (engineering) strain along one material axis, from T0 (stress free) to T.

    integral: ε = ∫_{T0}^{T} α dτ.   secant: ε = α(T)(T - T_ref) - α(T0)(T0 - T_ref).
    """
    if convention == "integral":
        return alpha.integral(T0, T)
    return alpha(T) * (T - T_ref) - alpha(T0) * (T0 - T_ref)


def transversely_isotropic_compliance(E11, E22, G12, nu12, nu23) -> np.ndarray:
    """6x6 compliance S (1/MPa), axis 1 the symmetry axis, G23 = E22 / (2(1 + ν23)); ValueError
    where a modulus is not positive (a tiny one can underflow to 0 in a temperature blend)."""
    if not (E11 > 0 and E22 > 0 and G12 > 0):
        raise ValueError(f"moduli must be positive: E11 = {E11:g}, E22 = {E22:g}, G12 = {G12:g} MPa")
    G23 = E22 / (2.0 * (1.0 + nu23))
    S = np.zeros((6, 6))
    S[0, 0] = 1.0 / E11
    S[1, 1] = S[2, 2] = 1.0 / E22
    S[0, 1] = S[1, 0] = S[0, 2] = S[2, 0] = -nu12 / E11
    S[1, 2] = S[2, 1] = -nu23 / E22
    S[3, 3] = 1.0 / G23
    S[4, 4] = S[5, 5] = 1.0 / G12
    return S


def isotropic_compliance(E, nu) -> np.ndarray:
    """6x6 compliance of an isotropic solid (1/MPa)."""
    return transversely_isotropic_compliance(E, E, E / (2.0 * (1.0 + nu)), nu, nu)


def stiffness_from_compliance(S: np.ndarray) -> np.ndarray:
    """C = S⁻¹ (MPa); raises ValueError unless S (hence C) is symmetric positive definite."""
    w = np.linalg.eigvalsh(S)
    if w.min() <= 0.0:
        raise ValueError(f"compliance not positive definite (smallest eigenvalue {w.min():.3g})")
    return np.linalg.inv(S)


@dataclass(frozen=True)
class TransverselyIsotropic:
    """Temperature-dependent fiber material (paper §2.1; docs/model.md, "Material law").

    Attributes:
        E11, E22, G12: sigmoid laws (MPa).
        nu12, nu23: Poisson's ratios.
        alpha11, alpha22: expansivities along a1 and a2 = a3 (1/°C).
        isotropic_elasticity: use E = E11(T), ν = ν12 (Mat-1, Mat-2).
        stiffness_scale: multiplies C (CTE case f).
    """

    E11: Sigmoid | Tabulated
    E22: Sigmoid | Tabulated
    G12: Sigmoid | Tabulated
    nu12: float | Tabulated
    nu23: float | Tabulated
    alpha11: Polynomial | Tabulated
    alpha22: Polynomial | Tabulated
    isotropic_elasticity: bool = False
    stiffness_scale: float = 1.0

    def compliance(self, T: float) -> np.ndarray:
        nu12 = self.nu12(T) if callable(self.nu12) else self.nu12
        nu23 = self.nu23(T) if callable(self.nu23) else self.nu23
        if self.isotropic_elasticity:
            return isotropic_compliance(self.E11(T), nu12) / self.stiffness_scale
        return transversely_isotropic_compliance(self.E11(T), self.E22(T), self.G12(T),
                                                 nu12, nu23) / self.stiffness_scale

    def stiffness(self, T: float) -> np.ndarray:
        """6x6 C(T) in the material frame (MPa)."""
        return stiffness_from_compliance(self.compliance(T))

    def thermal_strains(self, T: float, T0: float, convention: str, T_ref: float) -> np.ndarray:
        """Free engineering thermal strains (ε11, ε22, ε33) along the material axes."""
        e1 = thermal_strain(self.alpha11, T, T0, convention, T_ref)
        e2 = thermal_strain(self.alpha22, T, T0, convention, T_ref)
        return np.array([e1, e2, e2])


@dataclass(frozen=True)
class Isotropic:
    """Temperature-independent isotropic solid (epoxy core). E in MPa, α in 1/°C."""

    E: float
    nu: float
    alpha: float

    def stiffness(self, T: float) -> np.ndarray:
        return stiffness_from_compliance(isotropic_compliance(self.E, self.nu))

    def thermal_strains(self, T: float, T0: float, convention: str, T_ref: float) -> np.ndarray:
        e = thermal_strain(Polynomial(0.0, 0.0, self.alpha), T, T0, convention, T_ref)
        return np.array([e, e, e])


class _Compliance:
    """One engineering constant of the Choy table from its log-interpolated compliances."""

    def __init__(self, what: str):
        self.what = what
        c = {k: Tabulated(CHOY1984["T"], np.array(CHOY1984[k]) * 1e-3) for k in ("S11", "S12", "S22", "S23", "S55")}
        self.c = c

    def __call__(self, T: float) -> float:
        c = self.c
        return {"E11": lambda: 1.0 / c["S11"](T), "E22": lambda: 1.0 / c["S22"](T),
                "G12": lambda: 1.0 / c["S55"](T), "nu12": lambda: -c["S12"](T) / c["S11"](T),
                "nu23": lambda: -c["S23"](T) / c["S22"](T)}[self.what]()


#: the columns of a material table and their interpolation in log (moduli) or linear
TABLE_COLUMNS = {"E11": True, "E22": True, "G12": True, "nu12": False, "nu23": False,
                 "alpha11": False, "alpha22": False}


def fiber_material(cfg) -> TransverselyIsotropic:
    """The fiber material of a Config: preset (the paper's sigmoid law, or Choy's tabulated
    compliances), explicit overrides, a material table's columns, then the paper's variant."""
    m = cfg.material
    p = {k: (getattr(m, k) if getattr(m, k) is not None else v) for k, v in NYLON66.items()}
    sig = lambda g, r: Sigmoid(p[g], p[r], p["Tg"], p["sigmoid_rate"])  # noqa: E731
    a11, a22 = Polynomial(*p["alpha11"]), Polynomial(*p["alpha22"])
    if m.preset == "choy1984":
        law = {k: _Compliance(k) for k in ("E11", "E22", "G12", "nu12", "nu23")}
    else:
        law = {"E11": sig("E11_glassy", "E11_rubbery"), "E22": sig("E22_glassy", "E22_rubbery"),
               "G12": sig("G12_glassy", "G12_rubbery"), "nu12": p["nu12"], "nu23": p["nu23"]}
    if m.table is not None:
        T = m.table["T"]
        for col, log in TABLE_COLUMNS.items():
            if col in m.table:
                f = Tabulated(T, m.table[col], log)
                if col == "alpha11":
                    a11 = f
                elif col == "alpha22":
                    a22 = f
                else:
                    law[col] = f
    if m.cte_scale is not None:
        a11, a22 = a11.scaled(m.cte_scale), a22.scaled(m.cte_scale)
    iso_el, scale = False, 1.0
    v = m.variant
    if v in ("mat1", "mat3"):
        a22 = a11  # isotropic CTE = the axial one
    if v in ("mat1", "mat2"):
        iso_el = True
    if v == "cte_a":
        a11, a22 = ZERO, ZERO
    elif v == "cte_b":
        a22 = ZERO
    elif v == "cte_c":
        a11 = ZERO
    elif v == "cte_d":
        a11 = a22.scaled(0.5)
    elif v == "cte_e":
        a22 = a11.scaled(0.5)
    elif v == "cte_f":
        scale = 10.0
    return TransverselyIsotropic(law["E11"], law["E22"], law["G12"], law["nu12"], law["nu23"], a11, a22,
                                 iso_el, scale)


def core_material(cfg) -> Isotropic:
    c = cfg.core
    p = {k: (getattr(c, k) if getattr(c, k) is not None else v) for k, v in EPOXY.items()}
    return Isotropic(p["E"], p["nu"], p["alpha"])
