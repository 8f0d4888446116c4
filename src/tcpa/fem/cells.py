"""The periodic model kinds (docs/model.md, "The helical-periodic cell"): a screw-periodic
cell of an infinitely long coil and a translation-periodic segment of an infinitely long straight
fiber, on the structures of `tcpa.fem.periodic`."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..config import Config
from ..geometry import Helix
from ..materials import core_material, fiber_material
from .assembly import Assembled, State
from .model import (FiberModel, SolidModel, _quadrature, build_contact, helix_layers, straight_fiber,
                    swept)

__all__ = ["PeriodicFiberModel", "PeriodicModel"]


@dataclass
class PeriodicModel(SolidModel):
    """The helical-periodic cell (docs/model.md, "The helical-periodic cell"): `periodic.angle`
    degrees of the coil, its back face tied to its front face by the coil's screw symmetry, so
    that it gives the interior of an infinitely long coil. Its length is one turn's (the pitch,
    mm); its own columns are the deformed coil diameter (mm) and the fiber's extra twist per
    length (rad/mm), and with contact (the cell against its own images, the turns above and
    below) the full coil's contact columns, the contact force per turn."""

    kind: ClassVar[str] = "periodic"
    clamped_group: ClassVar[str] = ""
    rigid_group: ClassVar[str] = ""

    @property
    def length(self) -> float:
        """mm, the undeformed pitch p (the length of one turn)."""
        return self.config.geometry.pitch

    @property
    def fiber_length(self) -> float:
        """mm, one turn's fiber (the helix's arc length per turn)."""
        return float(self.centerline.speed * 2.0 * math.pi)

    @property
    def axial_dof(self) -> tuple[int, float]:
        """δ, the change of the pitch; the load's work per segment is f P δ."""
        return self.structure.rp, self.structure.fraction

    @classmethod
    def build(cls, cfg: Config) -> "PeriodicModel":
        from .periodic import PeriodicStructure, RotatingPeriodicStructure, rotation_z

        g = cfg.geometry
        t0 = time.perf_counter()
        turns = cfg.periodic.angle / 360.0
        centerline = Helix(g.coil_radius, g.pitch, g.sign, turns)
        mesh = swept(cfg, centerline, helix_layers(cfg, turns))
        mesh_seconds = time.perf_counter() - t0
        blocks, frames, cores = _quadrature(cfg, centerline, mesh)
        Q = rotation_z(2.0 * math.pi * turns * g.sign)
        front, back = mesh.node_groups["bottom"], mesh.node_groups["top"]
        gauge = int(front[np.argmin(np.linalg.norm(mesh.nodes[front] - centerline.point(0.0), axis=1))])
        kind = RotatingPeriodicStructure if cfg.periodic.torque_free else PeriodicStructure
        contact = image_contact(cfg, mesh, centerline) if cfg.contact.enabled else None
        structure = kind(mesh.nodes, blocks, front, back, Q, turns, g.pitch * turns, gauge,
                         cfg.material.thermal_measure == "gradient", cfg.loading.mode == "isometric",
                         contact=contact)
        return cls(cfg, centerline, mesh, blocks, frames, cores, structure, fiber_material(cfg),
                   core_material(cfg), mesh_seconds, 1.0)

    @property
    def curve_columns(self) -> tuple[str, ...]:
        return ("coil_diameter", "twist_per_length") + super().curve_columns

    def measures(self, state: State, evaluation: Assembled):
        """coil_diameter: mm, twice the distance of the deformed centreline from the coil axis
        (at the front face's centre: every face of the screw-symmetric state is the same);
        twist_per_length: rad/mm, the deformed helix's torsion h k'/(R'² + k'²) minus the
        undeformed one's (in a screw-symmetric state the sections keep their angle to the
        helix's frame, so the fiber's twist per length is the torsion), k = pitch / 2π."""
        x = self.reference_point + state.u[self.structure.gauge_node]
        R1 = float(np.hypot(x[0], x[1]))
        g = self.config.geometry
        k0, k1 = g.pitch / (2 * math.pi), self.length_of(state) / (2 * math.pi)
        tau = lambda R, k: g.sign * k / (R * R + k * k)  # noqa: E731
        columns = {"coil_diameter": 2.0 * R1, "twist_per_length": tau(R1, k1) - tau(g.coil_radius, k0)}
        contact_columns, fields = super().measures(state, evaluation)
        return columns | contact_columns, fields


def image_contact(cfg: Config, mesh, centerline):
    """The cell's contact with its images (tcpa.fem.contact.images): the coil's contact on the
    cell's surface, with enough segments beside the turns above and below that K segment arcs
    cover twice the largest face extent plus the search distance."""
    from .contact.images import ImageContact, image_copies

    base = build_contact(cfg, mesh, centerline, caps=False)
    X = mesh.nodes[base.surface.faces]
    extent = float(np.linalg.norm(X - X.mean(axis=1)[:, None, :], axis=2).max())
    g = cfg.geometry
    f = cfg.periodic.angle / 360.0
    arc = centerline.speed * 2.0 * math.pi * f
    return ImageContact(base, len(mesh.nodes), f, g.sign, g.pitch,
                        image_copies(2.0 * extent + base.search, arc))


@dataclass
class PeriodicFiberModel(FiberModel):
    """A translation-periodic segment of an infinitely long straight twisted fiber (`fiber.periodic
    = true`): the top face follows the bottom one, u_top = R_z(θ)(X_bottom + u_bottom) − X_top +
    (L + δ) e_z, with the length change δ and (with `end_rotation = "free"`) the twist θ as
    global unknowns; no end effects, so the whole segment is the layered cylinder's state."""

    @classmethod
    def build(cls, cfg: Config) -> "PeriodicFiberModel":
        from .periodic import PeriodicStructure, RotatingPeriodicStructure

        t0 = time.perf_counter()
        centerline = straight_fiber(cfg)
        mesh = swept(cfg, centerline, cfg.fiber.layers)
        mesh_seconds = time.perf_counter() - t0
        length = centerline.length
        blocks, frames, cores = _quadrature(cfg, centerline, mesh)
        front, back = mesh.node_groups["bottom"], mesh.node_groups["top"]
        X = mesh.nodes[front]
        centre = int(front[np.argmin(np.linalg.norm(X, axis=1))])
        on_x = int(front[np.argmax(X[:, 0] - 1e3 * np.abs(X[:, 1]))])  # on the +x axis, the rim
        # translation-periodic: all three translations and the rotation about z are left free
        gauge = ((centre, 0), (centre, 1), (centre, 2), (on_x, 1))
        kind = RotatingPeriodicStructure if cfg.fiber.end_rotation == "free" else PeriodicStructure
        structure = kind(mesh.nodes, blocks, front, back, np.eye(3), 1.0, length, centre,
                         cfg.material.thermal_measure == "gradient", cfg.loading.mode == "isometric",
                         gauge)
        return cls(cfg, centerline, mesh, blocks, frames, cores, structure, fiber_material(cfg),
                   core_material(cfg), mesh_seconds, 1.0)

    def measures(self, state: State, evaluation: Assembled):
        """Axial strain δ/L, twist rate θ/L (rad/mm) and the torque about z (N·mm; the held
        torque with end_rotation = 'fixed')."""
        L = self.length
        return dict(twist_rate=float(state.psi[2]) / L, axial_strain=float(state.u_ref[2]) / L,
                    torque=float(evaluation.reaction[5])), {}
