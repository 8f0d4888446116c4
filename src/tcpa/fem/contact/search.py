"""Candidate (slave point, master face) pairs of a state (docs/model.md, "Contact between turns":
Search).

A k-d tree of the faces' current centres (rebuilt at every evaluation: the search follows the
deformation) gives the face pairs whose bounding spheres come within the search distance, in both
orders (every face is slave and master), less the pairs on one fiber closer than `exclusion` (mm
of arc length), so that a face does not contact its neighbours. Every slave point of the slave
face is then a candidate for the master face where it lies within the face's reach.
`cross_candidates` does the same between a slave surface and a separate set of master faces (the
periodic cell against its images), with no exclusion; `point_candidates` for single slave points
(the end caps') against the surface's faces, with the exclusion.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..elements import TRI6
from .surface import ContactSurface

__all__ = ["candidates", "cross_candidates", "point_candidates"]


def _face_boxes(xf: np.ndarray, kind: int):
    """Per face (nodal positions xf (nf, nfn, 3) mm): centre, extent (largest node distance from
    it), unit mean-plane normal and bulge (largest node distance from that plane)."""
    centre = xf.mean(axis=1)
    extent = np.linalg.norm(xf - centre[:, None, :], axis=2).max(axis=1)
    if kind != TRI6:
        nc = np.cross(xf[:, 2] - xf[:, 0], xf[:, 3] - xf[:, 1])
    else:
        nc = np.cross(xf[:, 1] - xf[:, 0], xf[:, 2] - xf[:, 0])
    nc /= np.linalg.norm(nc, axis=1)[:, None]
    bulge = np.abs(np.einsum("fak,fk->fa", xf - centre[:, None, :], nc)).max(axis=1)
    return centre, extent, nc, bulge


def _within_reach(pairs: np.ndarray, nq: int, pts: np.ndarray, box, search: float):
    """The slave points of each (slave face, master face) pair that lie within the master face's
    reach: inside its bounding sphere, and within `search` of its mean plane (plus the face's own
    bulge out of that plane)."""
    centre, extent, nc, bulge = box
    return _reach_kernel(np.ascontiguousarray(pairs, dtype=np.int64), nq, pts, centre, extent, nc,
                         bulge, search)


@njit(cache=True)
def _reach_kernel(pairs, nq, pts, centre, extent, nc, bulge, search):
    """_within_reach's loop: (cand_pt, cand_face), pair by pair and point by point."""
    n = len(pairs) * nq
    cand_pt = np.empty(n, dtype=np.int64)
    cand_face = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(len(pairs)):
        f = pairs[i, 1]
        r_sphere = extent[f] + search
        r_plane = bulge[f] + search
        for q in range(nq):
            p = pairs[i, 0] * nq + q
            d0 = pts[p, 0] - centre[f, 0]
            d1 = pts[p, 1] - centre[f, 1]
            d2 = pts[p, 2] - centre[f, 2]
            if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) <= r_sphere and \
                    abs(d0 * nc[f, 0] + d1 * nc[f, 1] + d2 * nc[f, 2]) <= r_plane:
                cand_pt[k] = p
                cand_face[k] = f
                k += 1
    return cand_pt[:k], cand_face[:k]


def candidates(surface: ContactSurface, x: np.ndarray, pts: np.ndarray, exclusion: float,
               search: float) -> tuple[np.ndarray, np.ndarray]:
    """(cand_pt, cand_face): slave point (index into pts, (nf·nq, 3) mm) and master face of each
    candidate at nodal positions x (n, 3) mm; exclusion, search: mm (Contact)."""
    s = surface
    box = _face_boxes(x[s.faces], s.kind)
    centre, extent = box[0], box[1]
    pairs = cKDTree(centre).query_pairs(2.0 * extent.max() + search, output_type="ndarray")
    pairs = np.vstack([pairs, pairs[:, ::-1]]) if len(pairs) else np.zeros((0, 2), dtype=np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    within = np.linalg.norm(centre[a] - centre[b], axis=1) <= extent[a] + extent[b] + search
    keep = within & ((s.body[a] != s.body[b]) | (np.abs(s.arc[a] - s.arc[b]) > exclusion))
    return _within_reach(pairs[keep], s.weight.shape[1], pts, box, search)


def cross_candidates(xs_faces: np.ndarray, xm_faces: np.ndarray, kind: int, nq: int,
                     pts: np.ndarray, search: float) -> tuple[np.ndarray, np.ndarray]:
    """(cand_pt, cand_face) between slave faces (nodal positions xs_faces (nfs, nfn, 3) mm, their
    slave points pts (nfs·nq, 3)) and master faces xm_faces (nfm, nfn, 3) of the same kind;
    cand_face indexes the master faces."""
    cs, es = _face_boxes(xs_faces, kind)[:2]
    box = _face_boxes(xm_faces, kind)
    cm, em = box[0], box[1]
    radius = es.max() + em.max() + search
    pairs = cKDTree(cs).sparse_distance_matrix(cKDTree(cm), radius, output_type="ndarray")
    a, b = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    within = np.linalg.norm(cs[a] - cm[b], axis=1) <= es[a] + em[b] + search
    return _within_reach(np.stack([a[within], b[within]], axis=1), nq, pts, box, search)


def point_candidates(surface: ContactSurface, x: np.ndarray, pts: np.ndarray, arc: np.ndarray,
                     body: np.ndarray, exclusion: float, search: float) -> tuple[np.ndarray, np.ndarray]:
    """(cand_pt, cand_face): slave points pts (k, 3) mm (at arc-length coordinates arc (k,) mm on
    fibers body (k,)) against the surface's faces at nodal positions x: the faces within whose
    reach a point lies, less those on its fiber closer than exclusion (mm of arc). The points
    come in groups of one (body, arc) (an end cap): each group's faces are looked up once, from
    its centre."""
    s = surface
    box = _face_boxes(x[s.faces], s.kind)
    centre, extent, nc, bulge = box
    tree = cKDTree(centre)
    keys, group = np.unique(np.stack([body, arc], axis=1), axis=0, return_inverse=True)
    out_pt, out_face = [], []
    for k, (b, a) in enumerate(keys):
        members = np.flatnonzero(group.ravel() == k)
        mid = pts[members].mean(axis=0)
        radius = np.linalg.norm(pts[members] - mid, axis=1).max()
        faces = np.asarray(tree.query_ball_point(mid, radius + extent.max() + search), dtype=np.int64)
        faces = faces[(s.body[faces] != b) | (np.abs(s.arc[faces] - a) > exclusion)]
        out_pt.append(np.repeat(members, len(faces)))
        out_face.append(np.tile(faces, len(members)))
    cand_pt = np.concatenate(out_pt) if out_pt else np.zeros(0, dtype=np.int64)
    cand_face = np.concatenate(out_face) if out_face else np.zeros(0, dtype=np.int64)
    rel = pts[cand_pt] - centre[cand_face]
    keep = ((np.linalg.norm(rel, axis=1) <= extent[cand_face] + search)
            & (np.abs(np.einsum("ck,ck->c", rel, nc[cand_face])) <= bulge[cand_face] + search))
    return cand_pt[keep], cand_face[keep]
