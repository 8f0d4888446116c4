"""Abaqus / CalculiX input deck of a tcpa model: the same mesh (C3D20 / C3D15, node order
identical to tcpa's), one element set per annulus and the core, a per-element material
orientation distribution, temperature-dependent engineering constants and orthotropic expansion
tables, the clamp, the rigid end with its reference (and rotation) node, and the two steps with
NLGEOM and tcpa's increments.

Thermal strain: tables of secant coefficients with ZERO = T0, α_s(T) = ε(T) / (T - T0) with ε
tcpa's thermal strain (either convention), so the deck's ε = α_s(T)(T - T0) is tcpa's at the
table temperatures; between them CalculiX interpolates α_s linearly (tables every 2 °C keep that
error far below 0.1 %). Differences that remain unless tcpa is told to match: CalculiX 2.20
subtracts ε_th from the displacement gradient, E_e = E(F - ε_th), a non-objective law
(tcpa's default subtracts E_th = ε + ε²/2 from the Green strain; `material.thermal_measure =
"gradient"` reproduces CalculiX's law, docs/verification.md), and holds one frame per element
(tcpa's `mesh.orientation = "element"` does the same, for comparisons).
Hexahedra are C3D20 (`mesh.integration = "full"`, 27 points as tcpa) or C3D20R (2×2×2 as tcpa);
wedges are C3D15 (CalculiX integrates them with 9 points, tcpa with 18 or 12).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .config import Config, ConfigError
from .fem.model import CoilModel

__all__ = ["check_exportable", "write_inp", "secant_coefficient"]

_ABAQUS_TYPE = {("hexahedron20", "full"): "C3D20", ("hexahedron20", "reduced"): "C3D20R",
                ("wedge15", "full"): "C3D15", ("wedge15", "reduced"): "C3D15",
                ("tetra10", "full"): "C3D10", ("tetra10", "reduced"): "C3D10"}


def secant_coefficient(material, T: float, T0: float, convention: str, T_ref: float) -> np.ndarray:
    """α_s (3,) with α_s (T - T0) = tcpa's thermal strain along the material axes (1/°C)."""
    if abs(T - T0) < 1e-9:
        h = 1e-3
        return (material.thermal_strains(T0 + h, T0, convention, T_ref)
                - material.thermal_strains(T0 - h, T0, convention, T_ref)) / (2 * h)
    return material.thermal_strains(T, T0, convention, T_ref) / (T - T0)


def _lines(values, per_line=8):
    out = []
    for i in range(0, len(values), per_line):
        out.append(", ".join(str(v) for v in values[i:i + per_line]))
    return out


def _temperature_table(T0: float, T_end: float, step: float = 2.0) -> list[float]:
    lo, hi = sorted((T0, T_end))
    temps = list(np.arange(lo, hi, step)) + [hi]
    return [float(t) for t in temps]


def check_exportable(cfg: Config) -> None:
    """Raise ConfigError where the deck cannot hold the model."""
    if cfg.mesh.element != "hex20":
        raise ConfigError("mesh.element", cfg.mesh.element, "must be 'hex20' for export-inp: "
                          "CalculiX has no 27-node hexahedron or 18-node wedge")
    if cfg.model.kind == "periodic":
        raise ConfigError("model.kind", cfg.model.kind, "cannot be exported: the deck has no "
                          "screw-periodic constraint (export the coil or the fiber)")
    if cfg.loading.mode != "isotonic":
        raise ConfigError("loading.mode", cfg.loading.mode, "must be 'isotonic' for export-inp (the "
                          "deck applies the load; a held end is not written)")
    if cfg.loading.cycle:
        raise ConfigError("loading.cycle", True, "must be false for export-inp (the deck has the "
                          "load and heating steps only)")


def write_inp(model: CoilModel, path: str | Path) -> Path:
    """Write the model's input deck; returns the path. Node NN+1 is the reference node, NN+2 the
    rigid body's rotation node (its displacements are the rotation)."""
    cfg = model.config
    check_exportable(cfg)
    ld, mat = cfg.loading, cfg.material
    T_ref = mat.T_ref if mat.T_ref is not None else ld.T0
    mesh, st = model.mesh, model.structure
    nn = len(mesh.nodes)
    ref, rot = nn + 1, nn + 2
    L: list[str] = ["*HEADING", f"tcpa {cfg.model.kind}: exported model (units mm, N, MPa, degC)"]
    L.append("*NODE, NSET=NALL")
    for i, x in enumerate(mesh.nodes, start=1):
        L.append(f"{i}, {x[0]:.12g}, {x[1]:.12g}, {x[2]:.12g}")
    X = st.reference_point
    L.append("*NODE, NSET=NREF")
    L.append(f"{ref}, {X[0]:.12g}, {X[1]:.12g}, {X[2]:.12g}")
    L.append("*NODE, NSET=NROT")
    L.append(f"{rot}, {X[0]:.12g}, {X[1]:.12g}, {X[2]:.12g}")
    eid = 0
    sets: dict[str, list[int]] = {}
    frames = []
    for b, eb, fr in zip(model.blocks, mesh.blocks, model.frames):
        ne, nq = b.shape
        etype = _ABAQUS_TYPE[(b.kind, cfg.mesh.integration)]
        L.append(f"*ELEMENT, TYPE={etype}, ELSET=E{b.kind.upper()}")
        Q = fr.Q.reshape(ne, nq, 3, 3).mean(axis=1)  # the element's frame (constant if 'element')
        for e in range(ne):
            eid += 1
            nodes = (b.conn[e] + 1).tolist()
            L.append(f"{eid}, " + ", ".join(map(str, nodes[:15])) + ("," if len(nodes) > 15 else ""))
            if len(nodes) > 15:
                L.append(", ".join(map(str, nodes[15:])))
            name = "CORE" if eb.core[e] else f"ANNULUS_{eb.annulus[e]}"
            sets.setdefault(name, []).append(eid)
            if not eb.core[e]:
                a = Q[e, :, 0] / np.linalg.norm(Q[e, :, 0])
                c = Q[e, :, 1] - (Q[e, :, 1] @ a) * a
                frames.append((eid, a, c / np.linalg.norm(c)))
    for name, ids in sets.items():
        L.append(f"*ELSET, ELSET={name}")
        L += _lines(ids, 16)
    fiber_sets = [n for n in sets if n != "CORE"]
    L.append("*ELSET, ELSET=FIBER")
    L += _lines(fiber_sets, 8)
    clamped = mesh.node_groups["bottom" if model.kind == "fiber" else "top"]
    rigid = mesh.node_groups["top" if model.kind == "fiber" else "bottom"]
    L.append("*NSET, NSET=CLAMPED")
    L += _lines((clamped + 1).tolist(), 16)
    L.append("*NSET, NSET=RIGID")
    L += _lines((rigid + 1).tolist(), 16)
    # orientations: a = material axis 1, b = axis 2
    L.append("*DISTRIBUTION, NAME=FRAMES")
    L.append(", 1., 0., 0., 0., 1., 0.")
    for e, a, c in frames:
        L.append(f"{e}, {a[0]:.10g}, {a[1]:.10g}, {a[2]:.10g}, {c[0]:.10g}, {c[1]:.10g}, {c[2]:.10g}")
    L.append("*ORIENTATION, NAME=TWIST, SYSTEM=RECTANGULAR")
    L.append("FRAMES")
    temps = _temperature_table(ld.T0, ld.T_end)
    fib = model.fiber
    L.append("*MATERIAL, NAME=FIBER")
    L.append("*ELASTIC, TYPE=ENGINEERING CONSTANTS")
    for T in temps:
        S = fib.compliance(T)
        E1, E2, E3 = 1 / S[0, 0], 1 / S[1, 1], 1 / S[2, 2]
        n12, n13, n23 = -S[0, 1] * E1, -S[0, 2] * E1, -S[1, 2] * E2
        G12, G13, G23 = 1 / S[5, 5], 1 / S[4, 4], 1 / S[3, 3]
        L.append(f"{E1:.10g}, {E2:.10g}, {E3:.10g}, {n12:.10g}, {n13:.10g}, {n23:.10g}, {G12:.10g}, {G13:.10g}")
        L.append(f"{G23:.10g}, {T:.10g}")
    L.append(f"*EXPANSION, TYPE=ORTHO, ZERO={ld.T0:.10g}")
    for T in temps:
        a = secant_coefficient(fib, T, ld.T0, mat.thermal_strain, T_ref)
        L.append(f"{a[0]:.12g}, {a[1]:.12g}, {a[2]:.12g}, {T:.10g}")
    L.append("*SOLID SECTION, ELSET=FIBER, MATERIAL=FIBER, ORIENTATION=TWIST")
    if "CORE" in sets:
        core = model.core
        L.append("*MATERIAL, NAME=CORE")
        L.append("*ELASTIC")
        L.append(f"{core.E:.10g}, {core.nu:.10g}")
        L.append(f"*EXPANSION, ZERO={ld.T0:.10g}")
        L.append(f"{core.alpha:.12g}")
        L.append("*SOLID SECTION, ELSET=CORE, MATERIAL=CORE")
    L.append(f"*RIGID BODY, NSET=RIGID, REF NODE={ref}, ROT NODE={rot}")
    L.append("*BOUNDARY")
    L.append("CLAMPED, 1, 3")
    names = [(ref, 1), (ref, 2), (ref, 3), (rot, 1), (rot, 2), (rot, 3)]
    for k in np.flatnonzero(st.fixed_ref):
        node, dof = names[k]
        L.append(f"{node}, {dof}, {dof}")
    L.append("*INITIAL CONDITIONS, TYPE=TEMPERATURE")
    L.append(f"NALL, {ld.T0:.10g}")
    L.append(f"NREF, {ld.T0:.10g}")
    L.append(f"NROT, {ld.T0:.10g}")
    force = model.load_vector(ld.load)
    span = abs(ld.T_end - ld.T0)
    for step, dt in ((1, 1.0 / ld.load_increments), (2, min(1.0, ld.temperature_step / span))):
        # tcpa's increments, with cut-backs allowed where Newton fails (as tcpa's own stepping)
        L.append("*STEP, NLGEOM, INC=10000")
        L.append("*STATIC")
        L.append(f"{dt:.12g}, 1.0, {dt * 2.0 ** -8:.12g}, {dt:.12g}")
        if step == 1:
            L.append("*CLOAD")
            L.append(f"{ref}, 3, {force[2]:.12g}")
        else:
            L.append("*TEMPERATURE")
            L.append(f"NALL, {ld.T_end:.10g}")
            L.append(f"NREF, {ld.T_end:.10g}")
            L.append(f"NROT, {ld.T_end:.10g}")
        L.append("*NODE PRINT, NSET=NREF")
        L.append("U")
        L.append("*NODE PRINT, NSET=NROT")
        L.append("U")
        L.append("*END STEP")
    path = Path(path)
    path.write_text("\n".join(L) + "\n")
    return path
