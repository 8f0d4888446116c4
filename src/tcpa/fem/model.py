"""The discrete models built from a Config: mesh, quadrature, material frames, material laws and
constraints, behind one interface (`SolidModel`) with one kind per `model.kind`: the coil (top
face clamped, bottom face rigid and tied to a reference point) and the straight twisted fiber.
For a load and a temperature a model builds the `Equilibrium` problem that Newton solves."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from ..config import Config
from ..geometry import Helix, Straight
from ..materials import core_material, fiber_material
from ..mesh import FiberMesh, swept_mesh, tet_mesh
from ..orientation import Frames, material_frames, rotate_stiffness, rotate_strain, stress_rotation
from .assembly import Assembled, QuadratureBlock, State, Structure, quadrature_block
from .contact import Contact, outer_surface
from .contact.surface import end_caps

__all__ = ["CoilModel", "Equilibrium", "FiberModel", "SolidModel", "build_contact",
           "build_model", "green_thermal_strain"]


def green_thermal_strain(eps: np.ndarray, measure: str = "stretch") -> np.ndarray:
    """E_th along the material axes from the engineering thermal strains ε: 'stretch':
    ε + ε²/2, so that a free body reaches the stretch 1 + ε exactly; 'linear' and 'gradient': ε
    ('gradient': the kernel subtracts it from the displacement gradient, CalculiX 2.20's way)."""
    return eps + 0.5 * eps**2 if measure == "stretch" else eps


@dataclass(frozen=True)
class Equilibrium:
    """Static equilibrium of a structure at one load and temperature: the problem Newton solves
    (`tcpa.solve.problem.Problem`). C, Eth: per block, the global-frame stiffness (MPa) and
    thermal Green strain at the temperature; ref_force: (3,) N at the reference point."""

    structure: Structure
    C: list[np.ndarray]
    Eth: list[np.ndarray]
    ref_force: np.ndarray

    @property
    def max_penetration(self) -> float:
        """mm a Newton step may push contact surfaces through each other (+inf: no contact)."""
        contact = self.structure.contact
        return contact.step_limit if contact is not None else np.inf

    @property
    def conservative(self) -> bool:
        """Whether the residual is the energy's gradient: not with friction between the turns."""
        contact = self.structure.contact
        return contact is None or contact.friction == 0.0

    @property
    def active_gap(self) -> float:
        """mm: contact points carry force below this gap (the law's smoothing δ; -inf: no contact)."""
        contact = self.structure.contact
        return contact.smoothing if contact is not None else -np.inf

    def evaluate(self, state: State, want_tangent: bool) -> Assembled:
        return self.structure.assemble(state, self.C, self.Eth, self.ref_force, want_tangent)

    def update(self, state: State, du: np.ndarray, step: float) -> State:
        return self.structure.update(state, du, step)

    @property
    def ordering(self) -> int | None:
        """PARDISO's ordering for the tangent's pattern: METIS's nested dissection (2) once the
        pattern couples turns in contact (on every such pattern measured it counted 1.5–1.9×
        fewer factorisation flops than minimum degree, docs/model.md "Solution procedure"), else
        None (the cheaper of the two, by PARDISO's count). Decided by the pattern alone, so that
        a resumed run, which grows its pattern back at once, factorises as the uninterrupted one."""
        return 2 if self._contact_coupled else None

    @property
    def factor_precision(self) -> str:
        """The precision of the tangent's factors where the solver's is 'auto'
        (`solver.factor_precision`): single once the pattern couples turns in contact, double
        before. The free coil's soft modes are where single factors lose their digits (on a
        20-annulus section, GMRES on them failed at almost every new tangent of the free heating,
        and the run took 93 factorisations against 36); once the turns bear on each other those
        modes are stiffened, and single factors took about as many factorisations as double ones
        (21 against 19 there from the closing on; 37 against 38 on the parametric coil) at 0.6×
        a factorisation's time (docs/model.md "Solution procedure").
        Single too where Newton factorises the tangent's symmetric part (CalculiX's thermal law,
        `symmetric_part`): those factors only precondition GMRES on the tangent itself, which
        corrects their rounding as it corrects their missing skew part (on the CalculiX bench
        81 Newton iterations and 377 GMRES iterations against 98 and 196, but factorisations at
        half the time: 43.0 s against 57.6 s at one thread, 2026-12-22).
        Decided by the pattern alone, like the ordering. A structure that does not tell whether
        contact has grown its pattern (the helical-periodic cell's: a 487-DOF pattern) gets
        double (single with CalculiX's law, as above), and the solver's own choice of ordering."""
        return "single" if self._contact_coupled or self._part_factorised else "double"

    @property
    def _part_factorised(self) -> bool:
        """Whether Newton factorises the tangent's symmetric part in its place (`symmetric_part`):
        an unsymmetric tangent, but not friction's."""
        st = self.structure
        return not st.symmetric and not (st.contact is not None and st.contact.friction > 0.0)

    @property
    def _contact_coupled(self) -> bool:
        """Whether contact has grown the structure's pattern (False where it does not tell)."""
        return getattr(self.structure, "contact_coupled", False)

    def symmetric_part(self, tangent: np.ndarray):
        """The upper triangle of the tangent's symmetric part (K + Kᵀ)/2 where the tangent is
        unsymmetric only by CalculiX's thermal kinematics (thermal_measure = 'gradient': its
        skew part is small), else None. Newton factorises it in place of the tangent and solves
        with the tangent itself by GMRES on those factors (tcpa.solve.newton)."""
        return self.structure.symmetric_upper(tangent) if self._part_factorised else None

    def matrices(self, tangent: np.ndarray):
        st = self.structure
        return (st.upper_matrix(tangent) if st.symmetric else None), st.matrix(tangent)


@dataclass
class SolidModel:
    """What every model kind shares: the meshed solid with its material frames and laws, the
    constraints, and the measures recorded per increment. A kind adds how it is built
    (`build`), its unloaded length and the curve columns of its own (`measures`)."""

    kind: ClassVar[str]
    clamped_group: ClassVar[str]  #: the mesh's node group held fixed
    rigid_group: ClassVar[str]  #: the node group tied to the reference point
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

    @classmethod
    def build(cls, cfg: Config) -> "SolidModel":
        raise NotImplementedError

    @property
    def curve_columns(self) -> tuple[str, ...]:
        """The names of the columns `measures` gives, in the curve's order: here the contact
        columns, N, -, mm: total contact force, points in contact, smallest gap (contact
        enabled), and with friction N: the total friction force."""
        contact = self.structure.contact
        if not contact:
            return ()
        return ("contact_force", "contact_points", "min_gap") + \
            (("friction_force",) if contact.friction > 0 else ())

    @property
    def field_names(self) -> tuple[str, ...]:
        """The names of the nodal fields `measures` gives: here mm, MPa: the contact gap and
        pressure at the surface nodes (contact enabled)."""
        return ("contact_gap", "contact_pressure") if self.structure.contact else ()

    @property
    def length(self) -> float:
        """mm, the unloaded length between the end faces' centres."""
        raise NotImplementedError

    def measures(self, state: State, evaluation: Assembled) -> tuple[dict[str, float], dict[str, np.ndarray]]:
        """The kind's own curve columns at a converged state (evaluation: its assembly), and its
        extra nodal fields for the field files: here the contact columns (total force N, points
        in contact, smallest gap mm) and the nodal gap and pressure fields, when contact is
        enabled."""
        contact = self.structure.contact
        if contact is None:
            return {}, {}
        cs = self.structure.contact_state(state)
        near = cs.gap[np.isfinite(cs.gap)]
        columns = dict(contact_force=contact.total_force(cs), contact_points=float((cs.gap < 0).sum()),
                       min_gap=float(near.min()) if len(near) else math.nan)
        if contact.friction > 0:
            columns["friction_force"] = contact.friction_force(cs)
        gap_n, p_n = contact.nodal_fields(cs, len(self.mesh.nodes))
        return columns, {"contact_gap": gap_n, "contact_pressure": p_n}

    @property
    def axial_dof(self) -> tuple[int, float]:
        """(i, f): the reduced unknown that carries the length, and the share f of the load's
        work per unit of it: a load P does work f P q_i, so that the passive axial stiffness is
        1 / (f (K⁻¹)_ii) (N/mm of `length`). Here the reference point's u_z (f = 1)."""
        return self.structure.rp + 2, 1.0

    def load_vector(self, P: float) -> np.ndarray:
        """N, the reference point's external force for a load P."""
        return np.array([0.0, 0.0, self.load_direction * P])

    def length_of(self, state) -> float:
        """mm, distance between the end faces' centres along z: L0 + (±) u_z(reference point)."""
        return self.length + self.load_direction * float(state.u_ref[2])

    def hold(self, state: State, shift: float) -> State:
        """A copy of state with the end placed at the length L0 + shift (mm; isometric mode,
        where the end's axial translation is a held DOF)."""
        held = state.copy()
        held.u_ref[2] = self.load_direction * shift
        self.structure.apply_reference(held)
        return held

    def axial_force(self, P: float, evaluation: Assembled) -> float:
        """N, the axial force on the end along the load direction: the load P where the end is
        free to move, the support's reaction where its axial position is held (isometric)."""
        if self.structure.fixed_ref[2]:
            return P + self.load_direction * float(evaluation.reaction[2])
        return P

    @property
    def cross_section(self) -> float:
        """mm², the fiber's cross-section π r_f²."""
        return math.pi * self.config.geometry.fiber_radius ** 2

    @property
    def fiber_length(self) -> float:
        """mm, the fiber's length along its centreline (the helix's arc length for the coil)."""
        c = self.centerline
        return float(c.fiber_length if isinstance(c, Helix) else c.length)

    def rotation_deg(self, state) -> float:
        """degrees, the reference point's rotation about z."""
        return float(np.degrees(state.psi[2]))

    @property
    def reference_point(self) -> np.ndarray:
        return self.structure.reference_point

    def initial_state(self) -> State:
        return State(np.zeros_like(self.mesh.nodes))

    def problem(self, T: float, P: float) -> Equilibrium:
        """The equilibrium problem at the uniform temperature T (°C) under the load P (N)."""
        C, E = self.material_arrays(T)
        return Equilibrium(self.structure, C, E, self.load_vector(P))

    def extrapolate(self, state: State, previous: State, factor: float, earlier: State | None = None,
                    curvature: float = 0.0, ratio: float = 1.0) -> State:
        """A first guess for the next increment: state + factor (state - previous), and with an
        earlier state the quadratic term + curvature ((state - previous) - ratio (previous -
        earlier)) (the path's second divided difference, in the weights the caller works out
        from the increments' values; u, u_ref and the rotation vector ψ are all additive
        coordinates)."""
        def along(a: np.ndarray, b: np.ndarray, c: np.ndarray | None) -> np.ndarray:
            guess = a + factor * (a - b)
            return guess if c is None else guess + curvature * ((a - b) - ratio * (b - c))

        e = earlier
        guess = State(along(state.u, previous.u, None if e is None else e.u),
                      along(state.u_ref, previous.u_ref, None if e is None else e.u_ref),
                      along(state.psi, previous.psi, None if e is None else e.psi), state.history)
        guess.psi[self.structure.fixed_ref[3:]] = 0.0
        self.structure.apply_reference(guess)
        return guess

    def commit(self, state: State) -> State:
        """A converged state with its history renewed for the next increment: the contact's
        friction anchors (tcpa.fem.contact.Contact.commit); the state itself without friction."""
        commit = getattr(self.structure, "commit", None)
        return commit(state) if commit is not None else state

    def pattern_keys(self) -> np.ndarray:
        """What the tangent's sparse pattern has grown by for contact (the structure's
        pattern_keys), for a checkpoint: restore_pattern gives a resumed run the same pattern."""
        return self.structure.pattern_keys

    def restore_pattern(self, keys: np.ndarray) -> None:
        """Grow the sparse pattern by a checkpoint's pattern_keys."""
        self.structure.restore_pattern(keys)

    def min_gap(self, state: State) -> float:
        """mm, the smallest contact gap of a state (+inf without contact or none near)."""
        cr = self.structure.contact_state(state)
        if cr is None:
            return np.inf
        finite = cr.gap[np.isfinite(cr.gap)]
        return float(finite.min()) if len(finite) else np.inf

    def touching(self, state: State) -> bool:
        """Whether any contact point of the state carries force (gap below the smoothing δ)."""
        c = self.structure.contact
        return c is not None and self.min_gap(state) < c.smoothing

    def penetrates(self, state: State) -> bool:
        """Whether the state pushes contact surfaces deeper into each other than one Newton step
        may."""
        c = self.structure.contact
        return c is not None and self.min_gap(state) < -c.step_limit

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


@dataclass
class CoilModel(SolidModel):
    """The TCPA: a helical fiber, top face clamped, bottom face rigid and loaded along -z, with
    self-contact between its turns when enabled (contact columns in the curve)."""

    kind: ClassVar[str] = "coil"
    clamped_group: ClassVar[str] = "top"
    rigid_group: ClassVar[str] = "bottom"

    @property
    def length(self) -> float:
        """mm, unloaded length N p."""
        return self.config.geometry.length

    @classmethod
    def build(cls, cfg: Config) -> "CoilModel":
        g, ms = cfg.geometry, cfg.mesh
        t0 = time.perf_counter()
        centerline = Helix(g.coil_radius, g.pitch, g.sign, g.turns)
        if ms.kind == "tet":
            mesh = tet_mesh(centerline, g.fiber_radius, cfg.twist.partitions, cfg.core.radius, ms.around,
                            ms.per_annulus, ms.per_turn)
        else:
            mesh = swept(cfg, centerline, helix_layers(cfg, g.turns))
        mesh_seconds = time.perf_counter() - t0
        blocks, frames, cores = _quadrature(cfg, centerline, mesh)
        fixed = np.zeros(6, dtype=bool)
        if cfg.loading.end == "paper":
            fixed[5] = True  # rotation about the coil axis
        else:
            fixed[[0, 1, 3, 4, 5]] = True  # linear guide: only u_z free
        fixed[2] = cfg.loading.mode == "isometric"  # the end's axial position prescribed
        contact = build_contact(cfg, mesh, centerline) if cfg.contact.enabled else None
        structure = Structure(mesh.nodes, blocks, mesh.node_groups[cls.clamped_group],
                              mesh.node_groups[cls.rigid_group], centerline.point(0.0), fixed,
                              cfg.material.thermal_measure == "gradient", contact)
        return cls(cfg, centerline, mesh, blocks, frames, cores, structure, fiber_material(cfg),
                   core_material(cfg), mesh_seconds, -1.0)


@dataclass
class FiberModel(SolidModel):
    """The straight twisted precursor fiber along +z: bottom clamped, top rigid with its
    reference point on the axis, pulled along +z, its rotation about z free or held
    (docs/model.md, "Mechanics"). Curve columns: twist rate, axial strain, torque."""

    kind: ClassVar[str] = "fiber"
    clamped_group: ClassVar[str] = "bottom"
    rigid_group: ClassVar[str] = "top"

    @property
    def length(self) -> float:
        """mm, the fiber's length."""
        return self.centerline.length

    @classmethod
    def build(cls, cfg: Config) -> "FiberModel":
        if cfg.fiber.periodic and cls is FiberModel:
            from .cells import PeriodicFiberModel

            return PeriodicFiberModel.build(cfg)
        t0 = time.perf_counter()
        centerline = straight_fiber(cfg)
        mesh = swept(cfg, centerline, cfg.fiber.layers)
        mesh_seconds = time.perf_counter() - t0
        length = centerline.length
        blocks, frames, cores = _quadrature(cfg, centerline, mesh)
        fixed = np.zeros(6, dtype=bool)
        fixed[[0, 1, 3, 4]] = True  # by symmetry; u_z and (if free) the rotation about z remain
        fixed[5] = cfg.fiber.end_rotation == "fixed"
        fixed[2] = cfg.loading.mode == "isometric"  # the end's axial position prescribed
        structure = Structure(mesh.nodes, blocks, mesh.node_groups[cls.clamped_group],
                              mesh.node_groups[cls.rigid_group], centerline.point(length), fixed,
                              cfg.material.thermal_measure == "gradient")  # no self-contact
        return cls(cfg, centerline, mesh, blocks, frames, cores, structure, fiber_material(cfg),
                   core_material(cfg), mesh_seconds, 1.0)

    @cached_property
    def sections(self) -> tuple[tuple[float, np.ndarray], tuple[float, np.ndarray]]:
        """The two node layers nearest z = L/4 and 3L/4, as (z, node indices)."""
        z = self.mesh.node_param
        L = self.centerline.param_end
        out = []
        for target in (0.25 * L, 0.75 * L):
            zl = z[np.argmin(np.abs(z - target))]
            out.append((float(zl), np.flatnonzero(np.abs(z - zl) < 1e-9 * L)))
        return out[0], out[1]

    def fiber_measures(self, state) -> tuple[float, float]:
        """(axial strain, twist rate in rad/mm) between the two sections: the change of the
        sections' mean axial displacement and mean rotation about z per length."""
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
    def curve_columns(self) -> tuple[str, ...]:
        """rad/mm, -, N·mm: twist rate, axial strain, torque between the measuring sections."""
        return ("twist_rate", "axial_strain", "torque")

    def measures(self, state: State, evaluation: Assembled):
        """Twist rate (rad/mm), axial strain and the torque about z (N·mm) the support applies."""
        eps, kappa = self.fiber_measures(state)
        return dict(twist_rate=kappa, axial_strain=eps, torque=float(evaluation.reaction[5])), {}


def _model_kinds() -> dict[str, type[SolidModel]]:
    from .cells import PeriodicModel

    return {"coil": CoilModel, "fiber": FiberModel, "periodic": PeriodicModel}


def swept(cfg: Config, centerline, layers: int) -> FiberMesh:
    """cfg's fiber section (annuli, core, divisions, element) swept along centerline in
    `layers` element layers."""
    g, ms = cfg.geometry, cfg.mesh
    return swept_mesh(centerline, g.fiber_radius, cfg.twist.partitions, cfg.core.radius, ms.around,
                      ms.per_annulus, layers, ms.element)


def helix_layers(cfg: Config, turns: float) -> int:
    """Element layers of `turns` turns of the coil at mesh.per_turn (at least one)."""
    return max(1, int(np.ceil(cfg.mesh.per_turn * turns - 1e-9)))


def straight_fiber(cfg: Config) -> Straight:
    """The straight fiber's centerline: fiber.length, or 40 r_f where unset (mm)."""
    g = cfg.geometry
    return Straight(cfg.fiber.length if cfg.fiber.length is not None else 40.0 * g.fiber_radius)


def _quadrature(cfg: Config, centerline, mesh: FiberMesh):
    """Per element block: the quadrature data, the material frames at its points and the core
    flags."""
    g, tw, ms = cfg.geometry, cfg.twist, cfg.mesh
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
    return blocks, frames, cores


def build_contact(cfg: Config, mesh, centerline, caps: bool = True) -> Contact:
    """The coil's self-contact (docs/model.md, "Contact between turns") with the config's penalty,
    exclusion and search rules; caps: with the end caps' slave points (not for the periodic
    cell, whose end faces are its seams)."""
    c, d = cfg.contact, cfg.geometry.fiber_diameter
    ends = np.concatenate([mesh.node_groups["top"], mesh.node_groups["bottom"]])
    arc = mesh.node_param * centerline.speed
    surface = outer_surface(mesh.nodes, mesh.blocks, ends, arc)
    cap_points = end_caps(mesh.nodes, mesh.blocks, ends, arc, surface.faces.shape[1]) if caps else None
    penalty = c.penalty
    if penalty is None:
        S = fiber_material(cfg).compliance(cfg.loading.T0)
        e_min = 1.0 / float(np.max(np.diag(S)[:3]))
        h = float(np.median(np.sqrt(surface.weight.sum(axis=1))))
        penalty = c.penalty_factor * e_min / h
    return Contact(surface, penalty, c.exclusion if c.exclusion is not None else 3.0 * d,
                   c.search if c.search is not None else 0.25 * d,
                   c.smoothing if c.smoothing is not None else 1e-3 * d, step_limit=0.01 * d,
                   caps=cap_points, friction=c.friction)


def build_model(cfg: Config) -> SolidModel:
    """The model of cfg's kind (`model.kind`): the coil or the straight fiber."""
    return _model_kinds()[cfg.model.kind].build(cfg)
