"""The discrete TCPA model built from a Config: mesh, quadrature, material frames, material laws
and constraints (top face clamped, bottom face rigid and tied to a reference point)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..config import Config
from ..geometry import Helix, Straight
from ..materials import core_material, fiber_material
from ..mesh import FiberMesh, swept_mesh, tet_mesh
from ..orientation import Frames, material_frames, rotate_stiffness, rotate_strain, stress_rotation
from .assembly import QuadratureBlock, Structure, quadrature_block
from .contact import Contact, outer_surface

__all__ = ["CoilModel", "build_contact", "build_model", "green_thermal_strain"]


def green_thermal_strain(eps: np.ndarray, measure: str = "stretch") -> np.ndarray:
    """E_th along the material axes from the engineering thermal strains ε: 'stretch':
    ε + ε²/2, so that a free body reaches the stretch 1 + ε exactly; 'linear' and 'gradient': ε
    ('gradient': the kernel subtracts it from the displacement gradient, CalculiX 2.20's way)."""
    return eps + 0.5 * eps**2 if measure == "stretch" else eps


@dataclass
class CoilModel:
    config: Config
    centerline: Helix | Straight
    mesh: FiberMesh
    blocks: list[QuadratureBlock]
    frames: list[Frames]  #: per block, flattened over (element, quadrature point)
    is_core: list[np.ndarray]  #: per block, (ne*nq,) bool
    structure: Structure
    fiber: object
    core: object
    mesh_seconds: float
    load_direction: float  #: ±1: the load acts along load_direction · e_z at the reference point

    @property
    def kind(self) -> str:
        return self.config.model.kind

    def load_vector(self, P: float) -> np.ndarray:
        """N, the reference point's external force for a load P."""
        return np.array([0.0, 0.0, self.load_direction * P])

    def length_of(self, state) -> float:
        """mm, distance between the end faces' centres along z: L0 + (±) u_z(reference point)."""
        return self.length + self.load_direction * float(state.u_ref[2])

    @cached_property
    def sections(self) -> tuple[tuple[float, np.ndarray], tuple[float, np.ndarray]]:
        """Straight fiber: the two node layers nearest z = L/4 and 3L/4, as (z, node indices)."""
        z = self.mesh.node_param
        L = self.centerline.param_end
        out = []
        for target in (0.25 * L, 0.75 * L):
            zl = z[np.argmin(np.abs(z - target))]
            out.append((float(zl), np.flatnonzero(np.abs(z - zl) < 1e-9 * L)))
        return out[0], out[1]

    def fiber_measures(self, state) -> tuple[float, float]:
        """Straight fiber: (axial strain, twist rate in rad/mm) between the two sections: the
        change of the sections' mean axial displacement and mean rotation about z per length."""
        (z1, n1), (z2, n2) = self.sections

        def section(nodes):
            X = self.mesh.nodes[nodes]
            x = X + state.u[nodes]
            far = np.hypot(X[:, 0], X[:, 1]) > 1e-9
            ang = np.arctan2(X[far, 0] * x[far, 1] - X[far, 1] * x[far, 0],
                             X[far, 0] * x[far, 0] + X[far, 1] * x[far, 1])
            return state.u[nodes, 2].mean(), ang.mean()

        w1, p1 = section(n1)
        w2, p2 = section(n2)
        return (w2 - w1) / (z2 - z1), (p2 - p1) / (z2 - z1)

    @property
    def reference_point(self) -> np.ndarray:
        return self.structure.reference_point

    @property
    def length(self) -> float:
        """mm, unloaded length: N p for the coil, the fiber's length for the straight fiber."""
        if isinstance(self.centerline, Straight):
            return self.centerline.length
        return self.config.geometry.length

    def material_arrays(self, T: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Global-frame stiffness C (ne, nq, 6, 6) and thermal Green strain (ne, nq, 6) per block
        at the uniform temperature T (°C)."""
        ld, m = self.config.loading, self.config.material
        T_ref = m.T_ref if m.T_ref is not None else ld.T0
        mats = [self.fiber, self.core]
        C_l = np.stack([mat.stiffness(T) for mat in mats])
        E_l = np.stack([green_thermal_strain(mat.thermal_strains(T, ld.T0, m.thermal_strain, T_ref),
                                             m.thermal_measure) for mat in mats])
        Cs, Es = [], []
        for b, fr, core in zip(self.blocks, self.frames, self.is_core):
            idx = core.astype(int)
            Ts = stress_rotation(fr.Q)
            C = rotate_stiffness(Ts, C_l[idx])
            E = rotate_strain(fr.Q, E_l[idx])
            ne, nq = b.shape
            Cs.append(np.ascontiguousarray(C.reshape(ne, nq, 6, 6)))
            Es.append(np.ascontiguousarray(E.reshape(ne, nq, 6)))
        return Cs, Es

    def element_axis(self) -> list[np.ndarray]:
        """Per block, the element-averaged material axis a1 (ne, 3), unit length."""
        out = []
        for b, fr in zip(self.blocks, self.frames):
            ne, nq = b.shape
            a1 = fr.Q[:, :, 0].reshape(ne, nq, 3).mean(axis=1)
            out.append(a1 / np.linalg.norm(a1, axis=1, keepdims=True))
        return out


def build_contact(cfg: Config, mesh, centerline) -> Contact:
    """The coil's self-contact (DESIGN §5) with the config's penalty, exclusion and search rules."""
    c, d = cfg.contact, cfg.geometry.fiber_diameter
    ends = np.concatenate([mesh.node_groups["top"], mesh.node_groups["bottom"]])
    surface = outer_surface(mesh.nodes, mesh.blocks, ends, mesh.node_param * centerline.speed)
    penalty = c.penalty
    if penalty is None:
        S = fiber_material(cfg).compliance(cfg.loading.T0)
        e_min = 1.0 / float(np.max(np.diag(S)[:3]))
        h = float(np.median(np.sqrt(surface.weight.sum(axis=1))))
        penalty = c.penalty_factor * e_min / h
    return Contact(surface, penalty, c.exclusion if c.exclusion is not None else 3.0 * d,
                   c.search if c.search is not None else 0.25 * d,
                   c.smoothing if c.smoothing is not None else 1e-3 * d, step_limit=0.01 * d)


def build_model(cfg: Config) -> CoilModel:
    """The coil (clamped top, rigid loaded bottom) or, for model.kind = 'fiber', the straight
    fiber along +z (clamped bottom, rigid top with its reference point on the axis, pulled along
    +z, rotation about z free or held)."""
    g, tw, ms = cfg.geometry, cfg.twist, cfg.mesh
    t0 = time.perf_counter()
    fiber_kind = cfg.model.kind == "fiber"
    if fiber_kind:
        length = cfg.fiber.length if cfg.fiber.length is not None else 40.0 * g.fiber_radius
        centerline = Straight(length)
        layers = cfg.fiber.layers
    else:
        centerline = Helix(g.coil_radius, g.pitch, g.sign, g.turns)
        layers = max(1, int(np.ceil(ms.per_turn * g.turns - 1e-9)))
    if ms.kind == "tet":
        mesh = tet_mesh(centerline, g.fiber_radius, tw.partitions, cfg.core.radius, ms.around,
                        ms.per_annulus, ms.per_turn)
    else:
        mesh = swept_mesh(centerline, g.fiber_radius, tw.partitions, cfg.core.radius, ms.around,
                          ms.per_annulus, layers, ms.element)
    mesh_seconds = time.perf_counter() - t0
    blocks, frames, cores = [], [], []
    s = cfg.fiber_twist_sign
    for eb in mesh.blocks:
        qb = quadrature_block(eb.kind, eb.connectivity, mesh.nodes, mesh.node_param, ms.integration)
        ne, nq = qb.shape
        if ms.orientation == "point":
            fr = material_frames(centerline, qb.X.reshape(-1, 3), qb.param.ravel(), g.fiber_radius,
                                 tw.surface_angle, s, tw.sampling, np.repeat(eb.annulus, nq),
                                 tw.partitions)
        else:  # one frame per element, at the mean of its quadrature points, for every point
            fe = material_frames(centerline, qb.X.mean(axis=1), qb.param.mean(axis=1), g.fiber_radius,
                                 tw.surface_angle, s, tw.sampling, eb.annulus, tw.partitions)
            fr = Frames(np.repeat(fe.Q, nq, axis=0), np.repeat(fe.alpha, nq), np.repeat(fe.rho, nq))
        blocks.append(qb)
        frames.append(fr)
        cores.append(np.repeat(eb.core, nq))
    fixed = np.zeros(6, dtype=bool)
    split = cfg.material.thermal_measure == "gradient"
    contact = None if fiber_kind or not cfg.contact.enabled else build_contact(cfg, mesh, centerline)
    if fiber_kind:
        fixed[[0, 1, 3, 4]] = True  # by symmetry; u_z and (if free) the rotation about z remain
        fixed[5] = cfg.fiber.end_rotation == "fixed"
        structure = Structure(mesh.nodes, blocks, mesh.node_groups["bottom"], mesh.node_groups["top"],
                              centerline.point(length), fixed, split)  # no self-contact
        direction = 1.0
    else:
        if cfg.loading.end == "paper":
            fixed[5] = True  # rotation about the coil axis
        else:
            fixed[[0, 1, 3, 4, 5]] = True  # linear guide: only u_z free
        structure = Structure(mesh.nodes, blocks, mesh.node_groups["top"], mesh.node_groups["bottom"],
                              centerline.point(0.0), fixed, split, contact)
        direction = -1.0
    return CoilModel(cfg, centerline, mesh, blocks, frames, cores, structure, fiber_material(cfg),
                     core_material(cfg), mesh_seconds, direction)
