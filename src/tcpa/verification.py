"""Independent checks of the 3D model, shared by the tests and the benchmark scripts: the straight
twisted fiber against the exact layered-cylinder solution, and the helical spring against the
classical open-coiled spring formula."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .analytic import layered_cylinder
from .config import Config, config_from_dict
from .materials import core_material, fiber_material
from .simulation import simulate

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
                      thermal_strain: str = "integral", temperature_step: float = 5.0,
                      element: str = "hex20") -> FiberComparison:
    """Heat a straight fiber (length 40 r_f, d = 1 mm) from 23 °C to T_end in the 3D model and
    compare with the exact linear layered-cylinder solution at T_end."""
    doc = {"model": {"kind": "fiber"}, "fiber": {"layers": layers, "end_rotation": end_rotation},
           "twist": {"surface_angle": surface_angle, "partitions": partitions, "sampling": sampling},
           "material": {"thermal_strain": thermal_strain},
           "loading": {"load": load, "T_end": T_end, "load_increments": 1,
                       "temperature_step": temperature_step},
           "mesh": {"around": around, "integration": integration, "element": element},
           "output": {"xdmf": False, "plot": False}}
    cfg = config_from_dict(doc)
    res = simulate(cfg, keep_fields=False)
    row = res.curve.iloc[-1]
    ld, g = cfg.loading, cfg.geometry
    exact = layered_cylinder(fiber_material(cfg), core_material(cfg), T_end, ld.T0, thermal_strain,
                             ld.T0, g.fiber_radius, surface_angle, cfg.fiber_twist_sign, partitions,
                             sampling, cfg.core.radius, axial_force=load,
                             torque=None if end_rotation == "fixed" else 0.0)
    return FiberComparison(cfg, float(row["axial_strain"]), float(row["twist_rate"]), float(row["torque"]),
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
    res = simulate(cfg, keep_fields=False)
    step1 = res.curve[res.curve["step"] == 1].iloc[-1]
    fib = fiber_material(cfg)
    T0 = cfg.loading.T0
    formula = open_coiled_spring_deflection(load, D, d, p, N, fib.E11(T0), fib.G12(T0))
    return SpringComparison(float(step1["length"]) - cfg.geometry.length, formula, res.summary["mesh"]["dof"])


# ----------------------------------------------------------------------------- Hertz contact
@dataclass(frozen=True)
class HertzRow:
    line_load: float  #: N/mm, force per unit length P
    half_width: float  #: mm, from the fitted pressure profile
    half_width_hertz: float  #: mm, b = sqrt(4 P R* / (π E*))
    peak_pressure: float  #: MPa, fitted p0
    peak_pressure_hertz: float  #: MPa, 2P / (π b)
    approach: float  #: mm, approach of the two rigid hubs
    active_points: int


def _graded(nodes, towards: float, g: float, radius: float, hub: float):
    """The section's nodes with the polar angle graded towards the angle `towards` and the radius
    outside the hub towards the surface (hertz_parallel_fibers); g = 0 leaves them as they are."""
    import numpy as np

    if g == 0.0:
        return nodes.copy()
    out = nodes.copy()
    rho = np.hypot(nodes[:, 0], nodes[:, 1])
    s = np.angle(np.exp(1j * (np.arctan2(nodes[:, 1], nodes[:, 0]) - towards)))
    theta = towards + s - g * np.sin(s)
    t = np.clip((rho - hub) / (radius - hub), 0.0, 1.0)
    rho_new = np.where(rho > hub, hub + (radius - hub) * (t + g * t * (1.0 - t)), rho)
    out[:, 0], out[:, 1] = rho_new * np.cos(theta), rho_new * np.sin(theta)
    return out


def hertz_parallel_fibers(line_loads=(2.0, 4.0, 8.0), radius: float = 0.5, E: float = 1000.0,
                          nu: float = 0.3, around: int = 128, rings: int = 16,
                          hub: float = 0.2, penalty_factor: float = 100.0,
                          grading: float = 0.0) -> list[HertzRow]:
    """Two identical parallel isotropic fibers (radius mm, E MPa) in plane strain pressed together
    by line loads P (N/mm): a one-layer slice of each, u_z held everywhere, fiber A's hub
    (nodes within `hub` mm of its axis) clamped, fiber B's hub rigid and pushed along -x.

    The contact half-width b comes from the second moment of the slave points' pressures on
    fiber B (for Hertz's p0 sqrt(1 - y²/b²): ∫ p y² dy / ∫ p dy = b²/4), p0 is the largest. Hertz:
    b² = 4 P R* / (π E*), R* = radius / 2, 1/E* = 2 (1 - ν²) / E. The approach is the hubs'
    relative displacement (its P-dependence is checked in the tests: d(δ/P)/d ln P = -1/(π E*),
    independent of where the load is applied).

    grading (0 <= g < 1) concentrates the section's elements at the contact line, where Hertz's
    zone (b ≪ radius at small loads) needs them: the polar angle from the contact line is mapped
    θ = s - g sin s (s uniform: elements (1 - g) times as wide there, 1 + g at the back)
    and the radius outside the hub ρ = hub + (radius - hub)(t + g t (1 - t)) (t uniform: elements
    1 - g times as deep at the surface).
    """
    import numpy as np

    from .fem.assembly import State, Structure, quadrature_block
    from .fem.contact import Contact, outer_surface
    from .fem.model import Equilibrium
    from .geometry import Straight
    from .materials import isotropic_compliance, stiffness_from_compliance
    from .mesh import ElementBlock, swept_mesh
    from .solve.linear import LinearSolver
    from .solve.newton import Timings, newton

    slice_len = 2.0 * math.pi * radius / around
    m = swept_mesh(Straight(slice_len), radius, rings, 0.0, around, 1, 1)
    n1 = len(m.nodes)
    offset = np.array([2.0 * radius * (1.0 - 1e-4), 0.0, 0.0])  # a touch of overlap: B starts held
    nodes = np.vstack([_graded(m.nodes, 0.0, grading, radius, hub),
                       _graded(m.nodes, math.pi, grading, radius, hub) + offset])
    blocks = [ElementBlock(b.kind, b.connectivity + k * n1, b.annulus, b.core)
              for k in (0, 1) for b in m.blocks]
    ends = np.concatenate([m.node_groups["top"], m.node_groups["bottom"]])
    ends = np.concatenate([ends, ends + n1])
    body = np.repeat([0, 1], n1)
    surface = outer_surface(nodes, blocks, ends, np.concatenate([m.node_param] * 2), body)
    h = float(np.median(np.sqrt(surface.weight.sum(axis=1))))
    contact = Contact(surface, penalty_factor * E / h, exclusion=1e9, search=0.1 * radius,
                      smoothing=1e-7 * radius)
    rho = np.linalg.norm(m.nodes[:, :2], axis=1)
    hub_nodes = np.flatnonzero(rho <= hub + 1e-12)
    qb = [quadrature_block(b.kind, b.connectivity, nodes, np.zeros(len(nodes)), "full") for b in blocks]
    fixed = np.array([False, True, True, True, True, True])
    free_z = np.setdiff1d(np.arange(2 * n1), np.concatenate([hub_nodes, hub_nodes + n1]))
    st = Structure(nodes, qb, hub_nodes, hub_nodes + n1, offset, fixed, contact=contact,
                   held=3 * free_z + 2)
    C6 = stiffness_from_compliance(isotropic_compliance(E, nu))
    C = [np.ascontiguousarray(np.broadcast_to(C6, b.shape + (6, 6))) for b in qb]
    Eth = [np.zeros(b.shape + (6,)) for b in qb]
    opts = Config().solver
    solver, timings = LinearSolver(opts.linear_solver, opts.factor_precision), Timings()
    state = State(np.zeros_like(nodes))
    E_star = E / (2.0 * (1.0 - nu**2))
    R_star = radius / 2.0
    rows = []
    for P in line_loads:
        force = np.array([-P * slice_len, 0.0, 0.0])
        state, status = newton(Equilibrium(st, C, Eth, force), state, opts, solver, timings)
        if not status.converged:
            raise RuntimeError(f"Hertz case P = {P} N/mm did not converge: {status.message}")
        cr = st.contact_state(state)
        pts = contact.slave_points(nodes + state.u)
        on_b = body[surface.faces[contact.pt_face, 0]] == 1
        pr = contact.pressure(cr)
        sel = on_b & (pr > 0)
        y = pts[sel, 1] - state.u_ref[1]
        w = surface.weight.ravel()[sel]
        # for p = p0 sqrt(1 - y²/b²): ∫ p y² / ∫ p = b² / 4 (a moment, robust to the profile's
        # discretisation); p0: the largest point pressure
        b_fit = 2.0 * math.sqrt(float((pr[sel] * w * y**2).sum() / (pr[sel] * w).sum()))
        p0_fit = float(pr[sel].max())
        b_h = math.sqrt(4.0 * P * R_star / (math.pi * E_star))
        rows.append(HertzRow(P, b_fit, b_h, p0_fit, 2.0 * P / (math.pi * b_h),
                             -float(state.u_ref[0]) + 2.0 * radius * 1e-4,
                             int(sel.sum())))
    return rows


@dataclass(frozen=True)
class CompressionRow:
    force: float  #: N, axial compressive force on the rigid end
    length: float  #: mm, coil length
    contact_force: float  #: N, total contact force
    min_gap: float  #: mm, smallest contact gap (negative: penetration)


def coil_compression(forces, pitch: float = 1.3, turns: float = 2.25, coil_diameter: float = 3.36,
                     fiber_diameter: float = 1.0, overrides: dict | None = None) -> list[CompressionRow]:
    """A coil pushed together along its axis at T0 until its turns touch: the guided
    rigid end (only its z translation free) carries compressive forces `forces` (N, increasing),
    each solved from the last, with the increment halved when Newton fails.

    A closed coil's length is N p_c, p_c the pitch at which neighbouring turns touch: ≈ d / cos φ
    (φ the helix angle, tan φ = p / (π D)) for a slender helix. The force–length curve stiffens
    there from the coil's spring rate to the contact's.
    """
    import numpy as np

    from .fem.assembly import State
    from .fem.model import Equilibrium, build_model
    from .solve.linear import LinearSolver
    from .solve.newton import Timings, newton

    doc = {"geometry": {"coil_diameter": coil_diameter, "fiber_diameter": fiber_diameter,
                        "pitch": pitch, "turns": turns},
           "loading": {"load": 0.0, "end": "guided"}, **(overrides or {})}
    cfg = config_from_dict(doc)
    model = build_model(cfg)
    st = model.structure
    C, E = model.material_arrays(cfg.loading.T0)
    solver, timings = LinearSolver(cfg.solver.linear_solver, cfg.solver.factor_precision), Timings()
    state, done, rows = State(np.zeros_like(model.mesh.nodes)), 0.0, []
    for target in forces:
        step, cuts = target - done, 0
        while done < target - 1e-12:
            P = min(done + step, target)
            # compression: the reference force points up (+z), against the load direction
            problem = Equilibrium(st, C, E, model.load_vector(-P))
            new, status = newton(problem, state, cfg.solver, solver, timings)
            if status.converged:
                state, done = new, P
            else:
                cuts += 1
                if cuts > cfg.solver.max_cutbacks:
                    raise RuntimeError(f"compression to {P:g} N did not converge: {status.message}")
                step *= 0.5
        cr = st.contact_state(state)
        g = cr.gap[np.isfinite(cr.gap)]
        rows.append(CompressionRow(done, model.length_of(state), st.contact.total_force(cr),
                                   float(g.min()) if len(g) else math.inf))
    return rows
