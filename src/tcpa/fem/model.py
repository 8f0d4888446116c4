"""The discrete TCPA model built from a Config: mesh, quadrature, material frames, material laws
and constraints (top face clamped, bottom face rigid and tied to a reference point)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..geometry import Helix
from ..materials import core_material, fiber_material
from ..mesh import FiberMesh, swept_mesh
from ..orientation import Frames, material_frames, rotate_stiffness, rotate_strain, stress_rotation
from .assembly import QuadratureBlock, Structure, quadrature_block

__all__ = ["CoilModel", "build_model", "green_thermal_strain"]


def green_thermal_strain(eps: np.ndarray) -> np.ndarray:
    """E_th = ε + ε²/2 along the material axes, so that a free body reaches the stretch 1 + ε."""
    return eps + 0.5 * eps**2


@dataclass
class CoilModel:
    config: Config
    centerline: Helix
    mesh: FiberMesh
    blocks: list[QuadratureBlock]
    frames: list[Frames]  #: per block, flattened over (element, quadrature point)
    is_core: list[np.ndarray]  #: per block, (ne*nq,) bool
    structure: Structure
    fiber: object
    core: object
    mesh_seconds: float

    @property
    def reference_point(self) -> np.ndarray:
        return self.structure.reference_point

    @property
    def length(self) -> float:
        """mm, unloaded length L0 = N p."""
        return self.config.geometry.length

    def material_arrays(self, T: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Global-frame stiffness C (ne, nq, 6, 6) and thermal Green strain (ne, nq, 6) per block
        at the uniform temperature T (°C)."""
        ld, m = self.config.loading, self.config.material
        T_ref = m.T_ref if m.T_ref is not None else ld.T0
        mats = [self.fiber, self.core]
        C_l = np.stack([mat.stiffness(T) for mat in mats])
        E_l = np.stack([green_thermal_strain(mat.thermal_strains(T, ld.T0, m.thermal_strain, T_ref))
                        for mat in mats])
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


def build_model(cfg: Config) -> CoilModel:
    g, tw, ms = cfg.geometry, cfg.twist, cfg.mesh
    t0 = time.perf_counter()
    helix = Helix(g.coil_radius, g.pitch, g.sign, g.turns)
    layers = max(1, int(np.ceil(ms.per_turn * g.turns - 1e-9)))
    mesh = swept_mesh(helix, g.fiber_radius, tw.partitions, cfg.core.radius, ms.around,
                      ms.per_annulus, layers)
    mesh_seconds = time.perf_counter() - t0
    blocks, frames, cores = [], [], []
    s = cfg.fiber_twist_sign
    for eb in mesh.blocks:
        qb = quadrature_block(eb.kind, eb.connectivity, mesh.nodes, mesh.node_param, ms.integration)
        ne, nq = qb.shape
        ann = np.repeat(eb.annulus, nq)
        fr = material_frames(helix, qb.X.reshape(-1, 3), qb.param.ravel(), g.fiber_radius,
                             tw.surface_angle, s, tw.sampling, ann, tw.partitions)
        blocks.append(qb)
        frames.append(fr)
        cores.append(np.repeat(eb.core, nq))
    fixed = np.zeros(6, dtype=bool)
    if cfg.loading.end == "paper":
        fixed[5] = True  # rotation about the coil axis
    else:
        fixed[[0, 1, 3, 4, 5]] = True  # linear guide: only u_z free
    ref = helix.point(0.0)
    structure = Structure(mesh.nodes, blocks, mesh.node_groups["top"], mesh.node_groups["bottom"],
                          ref, fixed)
    return CoilModel(cfg, helix, mesh, blocks, frames, cores, structure, fiber_material(cfg),
                     core_material(cfg), mesh_seconds)
