"""Exact linear solution of a heated, straight, twisted fiber: a layered cylinder of helically
rotated transversely isotropic annuli (Lekhnitskii's generalized plane strain with torsion).

Displacement in cylindrical coordinates (r, φ, z): u_r = u(r), u_φ = κ r z, u_z = ε0 z, so the
strains are ε_rr = u', ε_φφ = u/r, ε_zz = ε0, γ_φz = κ r and γ_rz = γ_rφ = 0 (the material has e_r
as a principal axis, so no shear couples to them). Per unit length the potential energy is

    Π = ∫₀^{r_f} ½ (ε - ε_th)·C(r)(ε - ε_th) 2πr dr - P ε0 - M κ,

with P (N) the axial force and M (N·mm) the torque. Its stationarity gives the radial equilibrium
dσ_rr/dr + (σ_rr - σ_φφ)/r = 0 with σ_rr(r_f) = 0 and the two global conditions
∫σ_zz dA = P, ∫σ_φz r dA = M. The radial ODE is solved by 1D quadratic finite elements whose
nodes conform to the annulus (and core) interfaces; refining them converges to the exact
solution of the layered problem (checked by refinement in the tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .orientation import rotate_stiffness, rotate_strain, stress_rotation, twist_angle

__all__ = ["CylinderSolution", "layered_cylinder"]


@dataclass(frozen=True)
class CylinderSolution:
    axial_strain: float  #: ε0
    twist_rate: float  #: κ, rad/mm, right-handed about +z
    torque: float  #: N·mm, the torque M carried (the reaction when κ is held at 0)
    r: np.ndarray  #: mm, nodes of the radial mesh
    u: np.ndarray  #: mm, radial displacement at r


def _cylindrical_frames(alpha: np.ndarray, s: int) -> np.ndarray:
    """Material frames in the (e_r, e_φ, e_z) basis: a1 = cos α e_z + s sin α e_φ, a3 = e_r."""
    n = len(alpha)
    Q = np.zeros((n, 3, 3))
    Q[:, 1, 0], Q[:, 2, 0] = s * np.sin(alpha), np.cos(alpha)
    Q[:, 1, 1], Q[:, 2, 1] = -np.cos(alpha), s * np.sin(alpha)
    Q[:, 0, 2] = 1.0
    return Q


def layered_cylinder(fiber, core, T: float, T0: float, convention: str, T_ref: float,
                     fiber_radius: float, surface_angle_deg: float, twist_sign: int,
                     partitions: int, sampling: str, core_radius: float = 0.0,
                     axial_force: float = 0.0, torque: float | None = 0.0,
                     elements_per_layer: int = 8) -> CylinderSolution:
    """Solve the linear layered cylinder at temperature T.

    Args:
        fiber, core: material objects (stiffness(T) -> 6x6, thermal_strains(...) -> 3 local
            engineering strains), as in tcpa.materials.
        axial_force: N, P.
        torque: N·mm, M; None holds κ = 0 (blocked torsion) and returns the reaction torque.
        elements_per_layer: quadratic 1D elements in each annulus.
    """
    width = fiber_radius / partitions
    breaks = sorted({round(k * width, 12) for k in range(partitions + 1)}
                    | ({round(core_radius, 12)} if core_radius > 0 else set()))
    edges = np.concatenate([np.linspace(a, b, elements_per_layer + 1)[:-1]
                            for a, b in zip(breaks[:-1], breaks[1:])] + [[fiber_radius]])
    ne = len(edges) - 1
    nn = 2 * ne + 1  # quadratic: vertices and mid-points
    r_nodes = np.empty(nn)
    r_nodes[0::2] = edges
    r_nodes[1::2] = 0.5 * (edges[:-1] + edges[1:])
    g, gw = np.polynomial.legendre.leggauss(4)
    # quadrature points, all elements
    a, b = edges[:-1, None], edges[1:, None]
    rq = 0.5 * (a + b) + 0.5 * (b - a) * g[None, :]  # (ne, nq)
    wq = 0.5 * (b - a) * gw[None, :] * 2 * math.pi * rq
    xi = g
    N = np.stack([0.5 * xi * (xi - 1), 1 - xi**2, 0.5 * xi * (xi + 1)], axis=-1)  # (nq, 3)
    dN = np.stack([xi - 0.5, -2 * xi, xi + 0.5], axis=-1)[None] * (2.0 / (b - a))[:, :, None]
    mid = 0.5 * (a[:, 0] + b[:, 0])
    is_core = mid < core_radius
    annulus = np.minimum((mid / width).astype(int) + 1, partitions)
    if sampling == "continuous":
        rho = rq
    elif sampling == "mean":
        rho = np.repeat(((annulus - 0.5) * width)[:, None], rq.shape[1], axis=1)
    else:
        rho = np.repeat((annulus * width)[:, None], rq.shape[1], axis=1)
    alpha = twist_angle(rho.ravel(), fiber_radius, surface_angle_deg)
    Q = _cylindrical_frames(alpha, twist_sign)
    core_q = np.repeat(is_core, rq.shape[1])
    Cf, Cc = fiber.stiffness(T), core.stiffness(T)
    C = rotate_stiffness(stress_rotation(Q), np.where(core_q[:, None, None], Cc, Cf))
    ef = fiber.thermal_strains(T, T0, convention, T_ref)
    ec = core.thermal_strains(T, T0, convention, T_ref)
    eth = rotate_strain(Q, np.where(core_q[:, None], ec, ef))  # (n, 6), cylindrical Voigt
    # unknowns: u at nodes 1..nn-1 (u(0) = 0), then ε0, κ
    nu = nn - 1
    ndof = nu + 2
    K = np.zeros((ndof, ndof))
    f = np.zeros(ndof)
    q = 0
    for e in range(ne):
        nodes = np.array([2 * e, 2 * e + 1, 2 * e + 2]) - 1  # -1: node 0 removed
        for k in range(rq.shape[1]):
            r = rq[e, k]
            B = np.zeros((6, ndof))
            for j, n_ in enumerate(nodes):
                if n_ >= 0:
                    B[0, n_] += dN[e, k, j]
                    B[1, n_] += N[k, j] / r
            B[2, nu] = 1.0
            B[3, nu + 1] = r
            Cq = C[q]
            K += wq[e, k] * B.T @ Cq @ B
            f += wq[e, k] * B.T @ Cq @ eth[q]
            q += 1
    f[nu] += axial_force
    if torque is None:
        free = np.arange(nu + 1)
        x = np.zeros(ndof)
        x[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
        M = float(K[nu + 1] @ x - f[nu + 1])
    else:
        f[nu + 1] += torque
        x = np.linalg.solve(K, f)
        M = float(torque)
    u = np.concatenate([[0.0], x[:nu]])
    return CylinderSolution(float(x[nu]), float(x[nu + 1]), M, r_nodes, u)
