"""The contact surface: the mesh's outer faces (end caps excepted), oriented outward, with their
slave points (docs/model.md, "Contact between turns": Surfaces); and the end caps' slave points.

Every face is both slave and master (two-pass). Its slave points are the face's quadrature points
(`tcpa.fem.elements.face_quadrature`: 3x3 Gauss on quad8 and quad9, 6 points on tri6) with their
reference areas; its shape functions are the element faces' (`tcpa.fem.elements.face_shape`).
The end caps (the fiber's flat ends, triangles and quadrilaterals of the section mesh) are slave
only (`CapPoints`): their points are kept out of the next turn's surface, the surface's points
out of no cap (a cap's rim is the surface's edge, and a turn pressing into a cap's face presses
on its rim first).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..elements import QUAD8, QUAD9, TRI6, element_type, face_quadrature, face_shape, reference_nodes

__all__ = ["CapPoints", "ContactSurface", "end_caps", "outer_surface"]

_FACES = {  # per element kind: faces as (corners..., mid-edge nodes...), VTK node order
    "hexahedron20": [(0, 1, 2, 3, 8, 9, 10, 11), (4, 5, 6, 7, 12, 13, 14, 15),
                     (0, 1, 5, 4, 8, 17, 12, 16), (1, 2, 6, 5, 9, 18, 13, 17),
                     (2, 3, 7, 6, 10, 19, 14, 18), (3, 0, 4, 7, 11, 16, 15, 19)],
    "wedge15": [(0, 1, 4, 3, 6, 13, 9, 12), (1, 2, 5, 4, 7, 14, 10, 13), (2, 0, 3, 5, 8, 12, 11, 14),
                (0, 1, 2, 6, 7, 8), (3, 4, 5, 9, 10, 11)],
    "hexahedron27": [(0, 1, 2, 3, 8, 9, 10, 11, 24), (4, 5, 6, 7, 12, 13, 14, 15, 25),
                     (0, 1, 5, 4, 8, 17, 12, 16, 22), (1, 2, 6, 5, 9, 18, 13, 17, 21),
                     (2, 3, 7, 6, 10, 19, 14, 18, 23), (3, 0, 4, 7, 11, 16, 15, 19, 20)],
    "wedge18": [(0, 1, 4, 3, 6, 13, 9, 12, 15), (1, 2, 5, 4, 7, 14, 10, 13, 16),
                (2, 0, 3, 5, 8, 12, 11, 14, 17), (0, 1, 2, 6, 7, 8), (3, 4, 5, 9, 10, 11)],
    "tetra10": [(0, 1, 2, 4, 5, 6), (0, 1, 3, 4, 8, 7), (1, 2, 3, 5, 9, 8), (2, 0, 3, 6, 7, 9)],
}
_FLIP = {8: [0, 3, 2, 1, 7, 6, 5, 4], 9: [0, 3, 2, 1, 7, 6, 5, 4, 8], 6: [0, 2, 1, 5, 4, 3]}
_KIND_OF_SIZE = {8: QUAD8, 9: QUAD9, 6: TRI6}


@dataclass(frozen=True)
class ContactSurface:
    """The outer surface: faces with outward normals, their slave points and exclusion data."""

    faces: np.ndarray  #: (nf, nfn) node indices, ordered so that the normal points outward
    kind: int  #: QUAD8, QUAD9 or TRI6
    arc: np.ndarray  #: (nf,) mm, arc-length coordinate of each face's centre along its fiber
    body: np.ndarray  #: (nf,) fiber id (faces of different fibers never exclude each other)
    zeta: np.ndarray  #: (nq, 2) slave points on the reference face
    phi: np.ndarray  #: (nq, nfn) shape functions there
    weight: np.ndarray  #: (nf, nq) mm², reference area of each slave point
    #: (nf, 4) bool: the face's sides ξ = -1, ξ = 1, η = -1, η = 1 (quad8/9) that no other face
    #: shares (at the end caps): blending keeps the full weight up to them (all False for tri6)
    open_side: np.ndarray


@dataclass(frozen=True)
class CapPoints:
    """The end caps' slave points, one row per point: the nodes of its cap face (padded to the
    contact surface's face size with the face's first node, whose shape function there is 0)."""

    faces: np.ndarray  #: (np, nfn) node indices of each point's cap face, padded
    phi: np.ndarray  #: (np, nfn) the face's shape functions at the point (0 on the padding)
    weight: np.ndarray  #: (np,) mm², reference area of each point
    arc: np.ndarray  #: (np,) mm, arc-length coordinate of the cap along its fiber
    body: np.ndarray  #: (np,) fiber id


def _boundary_faces(nodes: np.ndarray, blocks):
    """Per face size: (F (k, size) node indices, owner element centres (k, 3)) of the faces that
    no two elements share."""
    faces, owners = [], []
    for b in blocks:
        # the element's centre: its map at the reference element's centre (the mean of its
        # nodes lies off a long, curved element, outside thin ones, and turned faces inward)
        N, _ = element_type(b.kind).shape(reference_nodes(b.kind).mean(axis=0)[None])
        centroid = np.einsum("a,eak->ek", N[0], nodes[b.connectivity])
        for local in _FACES[b.kind]:
            faces.append(b.connectivity[:, list(local)])
            owners.append(centroid)
    by_size: dict[int, list] = {}
    for f, o in zip(faces, owners):
        by_size.setdefault(f.shape[1], []).append((f, o))
    corner_counts = {8: 4, 9: 4, 6: 3}
    all_keys = []
    for size, parts in by_size.items():
        nc = corner_counts[size]
        F = np.vstack([p[0] for p in parts])
        O = np.vstack([p[1] for p in parts])
        all_keys.append((size, F, O, np.sort(F[:, :nc], axis=1)))
    # a face is on the boundary if no other face (of any element) has the same corner set
    counts: dict[tuple, int] = {}
    for _, _, _, keys in all_keys:
        for k in map(tuple, keys):
            counts[k] = counts.get(k, 0) + 1
    out = []
    for size, F, O, keys in all_keys:
        once = np.array([counts[tuple(k)] == 1 for k in keys], dtype=bool)
        out.append((size, F[once], O[once]))
    return out


def _slave_points(kind: int, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(φ (nq, nfn), w (nf, nq) mm²): the shape functions at the face kind's quadrature points and
    each point's reference area on faces with nodal positions X (nf, nfn, 3) mm."""
    Z, W = face_quadrature(kind)
    phi = np.empty((len(Z), X.shape[1]))
    weight = np.empty((len(X), len(Z)))
    for q, (a, b) in enumerate(Z):
        Nq, dq, _ = face_shape(kind, a, b, 0.0)
        phi[q] = Nq
        t1 = np.einsum("a,fak->fk", dq[:, 0], X)
        t2 = np.einsum("a,fak->fk", dq[:, 1], X)
        weight[:, q] = W[q] * np.linalg.norm(np.cross(t1, t2), axis=1)
    return phi, weight


def outer_surface(nodes: np.ndarray, blocks, end_nodes: np.ndarray, node_arc: np.ndarray,
                  node_body: np.ndarray | None = None) -> ContactSurface:
    """Boundary faces of the mesh that are not end caps (faces with every node in end_nodes).

    Args:
        nodes: (n, 3) mm reference coordinates; blocks: mesh.ElementBlock's; node_arc: (n,) mm,
        arc-length coordinate of each node's section; node_body: (n,) fiber id (default 0).
    """
    body_of = np.zeros(len(nodes), dtype=np.int64) if node_body is None else np.asarray(node_body)
    on_end = np.zeros(len(nodes), dtype=bool)
    on_end[end_nodes] = True
    found = []
    for size, F, O in _boundary_faces(nodes, blocks):
        outer = ~on_end[F].all(axis=1)
        if outer.any():
            found.append((size, F[outer], O[outer]))
    if len(found) != 1:
        raise ValueError("contact needs one face kind on the outer surface, found "
                         f"{[s for s, _, _ in found]}")
    size, F, O = found[0]
    kind = _KIND_OF_SIZE[size]
    c0 = 1.0 / 3.0 if kind == TRI6 else 0.0
    N, dN, _ = face_shape(kind, c0, c0, 0.0)
    X = nodes[F]
    n = np.cross(np.einsum("a,fak->fk", dN[:, 0], X), np.einsum("a,fak->fk", dN[:, 1], X))
    flip = np.einsum("fk,fk->f", n, np.einsum("a,fak->fk", N, X) - O) < 0
    F = F.copy()
    F[flip] = F[flip][:, _FLIP[size]]
    Z = face_quadrature(kind)[0]
    phi, weight = _slave_points(kind, nodes[F])
    open_side = np.zeros((len(F), 4), dtype=bool)
    if kind != TRI6:
        sides = [F[:, [0, 3]], F[:, [1, 2]], F[:, [0, 1]], F[:, [3, 2]]]
        keys = [tuple(k) for side in sides for k in np.sort(side, axis=1)]
        count: dict[tuple, int] = {}
        for k in keys:
            count[k] = count.get(k, 0) + 1
        open_side = np.array([count[k] == 1 for k in keys]).reshape(4, len(F)).T
    return ContactSurface(F, kind, node_arc[F].mean(axis=1), body_of[F[:, 0]], Z, phi, weight,
                          open_side)


def end_caps(nodes: np.ndarray, blocks, end_nodes: np.ndarray, node_arc: np.ndarray, nfn: int,
             node_body: np.ndarray | None = None) -> CapPoints:
    """The slave points of the end caps (boundary faces with every node in end_nodes, of any
    kind: the section mesh's triangles and quadrilaterals), padded to nfn nodes per face (the
    contact surface's face size, 8 or 9).

    Args as outer_surface."""
    body_of = np.zeros(len(nodes), dtype=np.int64) if node_body is None else np.asarray(node_body)
    on_end = np.zeros(len(nodes), dtype=bool)
    on_end[end_nodes] = True
    faces, phis, weights = [], [], []
    for size, F, _ in _boundary_faces(nodes, blocks):
        F = F[on_end[F].all(axis=1)]
        if not len(F):
            continue
        phi, weight = _slave_points(_KIND_OF_SIZE[size], nodes[F])  # (nq, size), (nf, nq)
        nq = len(phi)
        padded = np.hstack([F, np.repeat(F[:, :1], nfn - size, axis=1)])
        faces.append(np.repeat(padded, nq, axis=0))  # face by face, point by point
        phis.append(np.tile(np.hstack([phi, np.zeros((nq, nfn - size))]), (len(F), 1)))
        weights.append(weight.ravel())
    if not faces:
        e = np.zeros(0)
        return CapPoints(np.zeros((0, nfn), dtype=np.int64), np.zeros((0, nfn)), e, e,
                         np.zeros(0, dtype=np.int64))
    F = np.vstack(faces)
    return CapPoints(F, np.vstack(phis), np.concatenate(weights), node_arc[F[:, 0]],
                     body_of[F[:, 0]])
