"""Swept structured quadratic mesh of a fiber along its centerline.

The circular cross-section is meshed once as a polar grid (rings that conform to the annulus
and core interfaces; 6-node triangles at the centre, 8-node quadrilaterals elsewhere) and swept
along the centerline into 15-node wedges and 20-node hexahedra (element = 'hex20'), or, with
9-node quadrilaterals, into 18-node wedges and 27-node hexahedra (element = 'hex27'). Every node
is placed on the exact geometry X = c(q) + s1 n(q) + s2 b(q), the quadrilaterals' centre nodes at
the polar midpoint of their ring sector. Node orderings follow VTK (= Abaqus C3D20 / C3D15).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ElementBlock", "FiberMesh", "section_radii", "swept_mesh", "tet_mesh"]


@dataclass(frozen=True)
class ElementBlock:
    """Elements of one type (meshio's name in kind)."""

    kind: str  # 'hexahedron20', 'wedge15', 'hexahedron27', 'wedge18' or 'tetra10' (meshio names)
    connectivity: np.ndarray  #: (n_elements, n_nodes_per_element) node indices
    annulus: np.ndarray  #: (n_elements,) 1-based annulus id of each element
    core: np.ndarray  #: (n_elements,) True where the element is in the core


@dataclass(frozen=True)
class FiberMesh:
    nodes: np.ndarray  #: (n_nodes, 3) mm, reference coordinates
    node_param: np.ndarray  #: (n_nodes,) centerline parameter (θ, rad) each node was swept from
    blocks: tuple[ElementBlock, ...]
    node_groups: dict[str, np.ndarray]  #: 'top', 'bottom'
    face_groups: dict[str, list[tuple[str, np.ndarray]]] = field(default_factory=dict)
    layers: int = 0  #: element layers along the fiber

    @property
    def n_elements(self) -> int:
        return sum(len(b.connectivity) for b in self.blocks)

    def element_groups(self, partitions: int) -> dict[str, list[np.ndarray]]:
        """'annulus_k' (k = 1..n) and 'core': per block, the element indices in the group."""
        groups = {f"annulus_{k}": [np.flatnonzero((b.annulus == k) & ~b.core) for b in self.blocks]
                  for k in range(1, partitions + 1)}
        groups["core"] = [np.flatnonzero(b.core) for b in self.blocks]
        return groups


def section_radii(fiber_radius: float, partitions: int, core_radius: float,
                  per_annulus: int) -> np.ndarray:
    """Ring radii 0 = r_0 < ... < r_m = r_f conforming to every annulus boundary k r_f / n and to
    the core radius; each interval split into per_annulus rings."""
    breaks = {round(k * fiber_radius / partitions, 12) for k in range(partitions + 1)}
    if core_radius > 0:
        breaks.add(round(core_radius, 12))
    b = np.array(sorted(breaks))
    radii = [0.0]
    for lo, hi in zip(b[:-1], b[1:]):
        radii += list(np.linspace(lo, hi, per_annulus + 1)[1:])
    return np.array(radii)


def _section(radii: np.ndarray, around: int, quad_centres: bool = False):
    """Polar quadratic section mesh. Returns (coords (n2,2), is_corner (n2,), tri6, quad8 (quad9
    with quad_centres: the ring sector's centre node last), ring of each tri / quad)."""
    m, A = len(radii) - 1, around
    coords: list[tuple[float, float]] = [(0.0, 0.0)]
    corner = [True]

    def add(r, phi, is_corner):
        coords.append((r * math.cos(phi), r * math.sin(phi)))
        corner.append(is_corner)
        return len(coords) - 1

    V = np.zeros((m + 1, A), dtype=np.int64)  # vertex nodes on circle j
    C = np.zeros((m + 1, A), dtype=np.int64)  # circumferential mid nodes on circle j
    Mr = np.zeros((m, A), dtype=np.int64)  # radial mid nodes in ring j
    for j in range(1, m + 1):
        for i in range(A):
            V[j, i] = add(radii[j], 2 * math.pi * i / A, True)
            C[j, i] = add(radii[j], 2 * math.pi * (i + 0.5) / A, False)
    for j in range(m):
        for i in range(A):
            Mr[j, i] = add(0.5 * (radii[j] + radii[j + 1]), 2 * math.pi * i / A, False)
    tri, quad, tri_ring, quad_ring = [], [], [], []
    for i in range(A):
        i1 = (i + 1) % A
        tri.append([0, V[1, i], V[1, i1], Mr[0, i], C[1, i], Mr[0, i1]])
        tri_ring.append(0)
        for j in range(1, m):
            q = [V[j, i], V[j + 1, i], V[j + 1, i1], V[j, i1], Mr[j, i], C[j + 1, i], Mr[j, i1], C[j, i]]
            if quad_centres:
                q.append(add(0.5 * (radii[j] + radii[j + 1]), 2 * math.pi * (i + 0.5) / A, False))
            quad.append(q)
            quad_ring.append(j)
    return (np.array(coords), np.array(corner), np.array(tri, dtype=np.int64).reshape(-1, 6),
            np.array(quad, dtype=np.int64).reshape(-1, 9 if quad_centres else 8), np.array(tri_ring),
            np.array(quad_ring))


def swept_mesh(centerline, fiber_radius: float, partitions: int, core_radius: float,
               around: int, per_annulus: int, layers: int, element: str = "hex20") -> FiberMesh:
    """Sweep the section along `centerline` (an object with param_end and
    section_to_space(q, s1, s2)) in `layers` equal element layers; element: 'hex20' (20-node
    hexahedra and 15-node wedges) or 'hex27' (27-node hexahedra and 18-node wedges)."""
    if element not in ("hex20", "hex27"):
        raise ValueError(f"element must be 'hex20' or 'hex27', got {element!r}")
    full = element == "hex27"
    radii = section_radii(fiber_radius, partitions, core_radius, per_annulus)
    xy, is_corner, tri, quad, tri_ring, quad_ring = _section(radii, around, quad_centres=full)
    n2 = len(xy)
    # nodes of the mid-layer sections: the corners (hex20: vertical mid-edge nodes), or the whole
    # section (hex27: also the side-face centres and the body centres)
    mid_ids = np.arange(n2) if full else np.flatnonzero(is_corner)
    mid_pos = -np.ones(n2, dtype=np.int64)
    mid_pos[mid_ids] = np.arange(len(mid_ids))
    L = layers
    # node numbering: full section at every even layer (2l), mid-layer nodes at odd layers (2l+1)
    per_pair = n2 + len(mid_ids)
    even = lambda l, k: l * per_pair + k  # noqa: E731
    odd = lambda l, k: l * per_pair + n2 + mid_pos[k]  # noqa: E731
    n_nodes = L * per_pair + n2
    q = np.empty(n_nodes)
    s = np.empty((n_nodes, 2))
    dq = centerline.param_end / L
    for l in range(L + 1):
        ids = even(l, np.arange(n2))
        q[ids], s[ids] = l * dq, xy
        if l < L:
            ids = odd(l, mid_ids)
            q[ids], s[ids] = (l + 0.5) * dq, xy[mid_ids]
    nodes = centerline.section_to_space(q, s[:, 0], s[:, 1])

    def sweep(el2d, n_corner):
        cs, ms = el2d[:, :n_corner], el2d[:, n_corner:2 * n_corner]
        out = []
        for l in range(L):
            parts = [even(l, cs), even(l + 1, cs), even(l, ms), even(l + 1, ms), odd(l, cs)]
            if full and n_corner == 4:  # VTK: faces x = -1, x = 1, y = -1, y = 1, z = -1, z = 1; centre
                ctr = el2d[:, 8:9]
                parts += [odd(l, ms[:, [3, 1, 0, 2]]), even(l, ctr), even(l + 1, ctr), odd(l, ctr)]
            elif full:  # VTK: faces (0,1,4,3), (1,2,5,4), (2,0,3,5)
                parts.append(odd(l, ms))
            out.append(np.hstack(parts))
        return np.vstack(out)

    mid = 0.5 * (radii[:-1] + radii[1:])
    width = fiber_radius / partitions
    ring_annulus = np.minimum((mid / width).astype(int) + 1, partitions)
    ring_core = mid < core_radius
    kinds = ("wedge18", "hexahedron27") if full else ("wedge15", "hexahedron20")
    blocks = []
    for kind, el2d, ring, nco in ((kinds[0], tri, tri_ring, 3), (kinds[1], quad, quad_ring, 4)):
        if len(el2d) == 0:
            continue
        conn = sweep(el2d, nco)
        ring_all = np.tile(ring, L)
        blocks.append(ElementBlock(kind, conn, ring_annulus[ring_all], ring_core[ring_all]))
    quad_name = "quad9" if full else "quad8"
    faces = {
        "bottom": [("triangle6", even(0, tri)), (quad_name, even(0, quad))],
        "top": [("triangle6", even(L, tri)), (quad_name, even(L, quad))],
    }
    groups = {"bottom": even(0, np.arange(n2)), "top": even(L, np.arange(n2))}
    return FiberMesh(nodes, q, tuple(blocks), groups, faces, L)


# gmsh 10-node tetrahedron → VTK / Abaqus C3D10: gmsh lists the edges (2,3) and (1,3) swapped
_GMSH_TET10_TO_VTK = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8]


def tet_mesh(helix, fiber_radius: float, partitions: int, core_radius: float, around: int,
             per_annulus: int, per_turn: int) -> FiberMesh:
    """The paper's mesh kind: second-order tetrahedra from gmsh, conforming to the annuli (and
    core). The section (circles as four arcs, `around` divisions around, size ≈ annulus width /
    per_annulus inside) is built in the normal plane at θ = 0 and extruded by gmsh's screw
    `twist` in quarter turns with per_turn/4 layers each, so every layer is an exact normal section
    of the helix; the extruded prisms are split into tetrahedra, then raised to order 2."""
    import gmsh

    radii = section_radii(fiber_radius, partitions, core_radius, 1)[1:]
    t, n, b = (v[0] for v in helix.frame(np.array([0.0])))
    c0 = helix.point(np.array([0.0]))[0]
    h = helix.handedness
    quarter_layers = max(1, int(round(per_turn / 4)))
    width = fiber_radius / partitions
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("tcpa")
        geo = gmsh.model.geo
        centre = geo.addPoint(*c0)
        loops, arcs_by_circle = [], []
        for r in radii:
            pts = [geo.addPoint(*(c0 + r * (np.cos(a) * n + np.sin(a) * b)), width / per_annulus)
                   for a in (0, np.pi / 2, np.pi, 1.5 * np.pi)]
            arcs = [geo.addCircleArc(pts[i], centre, pts[(i + 1) % 4]) for i in range(4)]
            arcs_by_circle.append(arcs)
            loops.append(geo.addCurveLoop(arcs))
        surfaces = [geo.addPlaneSurface([loops[0]])]
        for j in range(1, len(radii)):
            surfaces.append(geo.addPlaneSurface([loops[j], loops[j - 1]]))
        geo.synchronize()
        for arcs in arcs_by_circle:
            for a in arcs:
                gmsh.model.mesh.setTransfiniteCurve(a, around // 4 + 1)
        bottom = [(2, s) for s in surfaces]
        ring_volumes: list[list[int]] = [[] for _ in surfaces]
        current = bottom
        n_quarters = int(round(4 * helix.turns))
        for _ in range(n_quarters):
            out = geo.twist(current, 0, 0, 0, 0, 0, helix.pitch / 4, 0, 0, 1, h * np.pi / 2,
                            numElements=[quarter_layers], recombine=False)
            # out: for each input surface, (top surface, volume, lateral surfaces ...)
            tops, k = [], 0
            for j in range(len(current)):
                tops.append(out[k])
                ring_volumes[j].append(out[k + 1][1])
                k += 2 + (4 if j == 0 else 8)
            current = tops
        geo.synchronize()
        for j, vols in enumerate(ring_volumes):
            gmsh.model.addPhysicalGroup(3, vols, j + 1)
        gmsh.model.addPhysicalGroup(2, [s for _, s in bottom], 1001)
        gmsh.model.addPhysicalGroup(2, [s for _, s in current], 1002)
        gmsh.model.mesh.generate(3)
        gmsh.model.mesh.setOrder(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        coords = coords.reshape(-1, 3)
        conn_all, ring_of = [], []
        for j, vols in enumerate(ring_volumes):
            for v in vols:
                etypes, _, enodes = gmsh.model.mesh.getElements(3, v)
                for et, en in zip(etypes, enodes):
                    if et != 11:  # 11: 10-node tetrahedron
                        continue
                    e = en.reshape(-1, 10)[:, _GMSH_TET10_TO_VTK]
                    conn_all.append(e)
                    ring_of.append(np.full(len(e), j))
        face_nodes = {}
        for name, tag in (("bottom", 1001), ("top", 1002)):
            face_nodes[name] = gmsh.model.mesh.getNodesForPhysicalGroup(2, tag)[0]
    finally:
        gmsh.finalize()
    conn_tags = np.vstack(conn_all)
    used = np.unique(conn_tags)  # drop gmsh's unused (geometric centre) nodes
    index = -np.ones(int(tags.max()) + 1, dtype=np.int64)
    index[tags] = np.arange(len(tags))
    keep = index[used]
    nodes = coords[keep]
    renum = -np.ones(int(tags.max()) + 1, dtype=np.int64)
    renum[used] = np.arange(len(used))
    conn = renum[conn_tags]
    ring = np.concatenate(ring_of)
    mid = np.concatenate([[0.5 * radii[0]], 0.5 * (radii[:-1] + radii[1:])])
    ann = np.minimum((mid / width).astype(int) + 1, partitions)[ring]
    core = (mid < core_radius)[ring]
    # each node's centerline parameter: the polar angle, unwrapped onto the turn its height says
    phi = np.arctan2(h * nodes[:, 1], nodes[:, 0])
    guess = phi + 2 * np.pi * np.round((nodes[:, 2] / helix.k - phi) / (2 * np.pi))
    param = helix.closest_param(nodes, guess)
    # gmsh curves only boundary mid-edge nodes; interior ones sit on straight chords that cut
    # across the curved fiber. Place every mid-edge node exactly: the screw mean of its two
    # vertices in (θ, s1, s2), on the circle when both vertices lie on the same section circle.
    _, nf, bf = helix.frame(param)
    d = nodes - helix.point(param)
    s1, s2 = np.einsum("ni,ni->n", d, nf), np.einsum("ni,ni->n", d, bf)
    rho = np.hypot(s1, s2)
    edges = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]
    for k, (i, j) in enumerate(edges):
        a, c, m = conn[:, i], conn[:, j], conn[:, 4 + k]
        q = 0.5 * (param[a] + param[c])
        ms1, ms2 = 0.5 * (s1[a] + s1[c]), 0.5 * (s2[a] + s2[c])
        on_circle = (np.abs(rho[a] - rho[c]) < 1e-9 * fiber_radius) & (
            np.min(np.abs(rho[a][:, None] - radii[None, :]), axis=1) < 1e-9 * fiber_radius)
        ang = np.arctan2(ms2, ms1)
        ms1 = np.where(on_circle, rho[a] * np.cos(ang), ms1)
        ms2 = np.where(on_circle, rho[a] * np.sin(ang), ms2)
        nodes[m] = helix.section_to_space(q, ms1, ms2)
        param[m] = q
    groups = {k: renum[v] for k, v in face_nodes.items()}
    layers = n_quarters * quarter_layers
    block = ElementBlock("tetra10", conn, ann, core)
    return FiberMesh(nodes, param, (block,), groups, {}, layers)
