"""Local material frames of the twisted fiber (docs/model.md, "Material frames") and their Voigt rotations.

At a material point X: c(θ*) is the closest centerline point, t the unit tangent there,
e_ρ = (X - c)/ρ, e_φ = t × e_ρ. Twist (paper Eqn. 1): α(ρ) = atan(ρ / r_f · tan α_f).
Axes: a1 = cos α t + s sin α e_φ (s = +1 right-handed fiber twist), a3 = e_ρ, a2 = a3 × a1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Frames", "material_frames", "twist_angle", "stress_rotation", "rotate_stiffness",
           "rotate_strain"]

_VOIGT = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]


def twist_angle(rho: np.ndarray, fiber_radius: float, surface_angle_deg: float) -> np.ndarray:
    """α(ρ) = atan(ρ / r_f · tan α_f) in radians (ρ, r_f in mm; α_f in degrees)."""
    return np.arctan(np.asarray(rho) / fiber_radius * math.tan(math.radians(surface_angle_deg)))


@dataclass(frozen=True)
class Frames:
    Q: np.ndarray  #: (n, 3, 3) columns a1, a2, a3 in global coordinates
    alpha: np.ndarray  #: (n,) rad, twist angle used
    rho: np.ndarray  #: (n,) mm, distance from the centerline


def material_frames(centerline, X: np.ndarray, param0: np.ndarray, fiber_radius: float,
                    surface_angle_deg: float, twist_sign: int, sampling: str,
                    annulus: np.ndarray, partitions: int) -> Frames:
    """Frames at points X (n, 3) of the fiber; param0 is a guess of each point's centerline
    parameter, annulus its 1-based annulus id (used by the 'mean' and 'outer' samplings)."""
    q = centerline.closest_param(X, param0)
    t, _, _ = centerline.frame(q)
    d = X - centerline.point(q)
    d -= np.einsum("ni,ni->n", d, t)[:, None] * t  # exactly normal to t
    rho = np.linalg.norm(d, axis=1)
    e_rho = d / np.maximum(rho, 1e-300)[:, None]
    e_phi = np.cross(t, e_rho)
    width = fiber_radius / partitions
    if sampling == "continuous":
        r = rho
    elif sampling == "mean":
        r = (annulus - 0.5) * width
    else:
        r = annulus * width
    alpha = twist_angle(r, fiber_radius, surface_angle_deg)
    a1 = np.cos(alpha)[:, None] * t + twist_sign * np.sin(alpha)[:, None] * e_phi
    a3 = e_rho
    a2 = np.cross(a3, a1)
    return Frames(np.stack([a1, a2, a3], axis=-1), alpha, rho)


def stress_rotation(Q: np.ndarray) -> np.ndarray:
    """T_σ (n, 6, 6) with σ_global = T_σ σ_local (Voigt) for frames Q (n, 3, 3), whose columns are
    the local axes in global coordinates. Strains (engineering) rotate with T_σ⁻ᵀ."""
    n = Q.shape[0]
    T = np.empty((n, 6, 6))
    for I, (i, j) in enumerate(_VOIGT):
        for A, (a, b) in enumerate(_VOIGT):
            if a == b:
                T[:, I, A] = Q[:, i, a] * Q[:, j, a]
            else:
                T[:, I, A] = Q[:, i, a] * Q[:, j, b] + Q[:, i, b] * Q[:, j, a]
    return T


def rotate_stiffness(Ts: np.ndarray, C_local: np.ndarray) -> np.ndarray:
    """C_global = T_σ C_local T_σᵀ (n, 6, 6); C_local (6, 6) or (n, 6, 6)."""
    C_local = np.broadcast_to(C_local, Ts.shape)
    return np.einsum("nij,njk,nlk->nil", Ts, C_local, Ts, optimize=True)


def rotate_strain(Q: np.ndarray, principal: np.ndarray) -> np.ndarray:
    """Global Voigt strain (engineering shears) of a strain tensor diagonal in the local frame:
    Q diag(principal) Qᵀ. principal (n, 3) or (3,)."""
    principal = np.broadcast_to(principal, Q.shape[:1] + (3,))
    E = np.einsum("nia,na,nja->nij", Q, principal, Q)
    return np.stack([E[:, 0, 0], E[:, 1, 1], E[:, 2, 2], 2 * E[:, 1, 2], 2 * E[:, 0, 2],
                     2 * E[:, 0, 1]], axis=1)
