"""Candidate (slave point, master face) pairs of a state (docs/model.md, "Contact between turns":
Search).

A k-d tree of the faces' current centres gives the face pairs whose bounding spheres come
within the search distance, in both
orders (every face is slave and master), less the pairs on one fiber closer than `exclusion` (mm
of arc length), so that a face does not contact its neighbours. Every slave point of the slave
face is then a candidate for the master face where it lies within the face's reach.
`cross_candidates` does the same between a slave surface and a separate set of master faces (the
periodic cell against its images), with no exclusion. The end caps' slave points, when given,
are candidates for the surface's faces within their reach, with the exclusion.

`CandidateList` keeps a search, widened by a skin, between evaluations (a Verlet list): it is
searched afresh only once a node of the faces has moved by a sixth of the skin, and at each use
gives exactly the candidates a fresh search would.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..elements import TRI6
from .surface import CapPoints, ContactSurface

__all__ = ["CandidateList", "candidates", "cross_candidates"]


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
    reach (_in_reach)."""
    cand_pt = (pairs[:, 0][:, None] * nq + np.arange(nq)).ravel()
    cand_face = np.repeat(pairs[:, 1], nq)
    return _in_reach(cand_pt, cand_face, pts, box, search)


def _in_reach(cand_pt: np.ndarray, cand_face: np.ndarray, pts: np.ndarray, box, search: float):
    """The (point, face) candidates whose point lies within the face's reach: inside its bounding
    sphere, and within `search` of its mean plane (plus the face's own bulge out of that
    plane)."""
    centre, extent, nc, bulge = box
    keep = _reach_mask(np.ascontiguousarray(cand_pt, dtype=np.int64),
                       np.ascontiguousarray(cand_face, dtype=np.int64), pts, centre, extent, nc,
                       bulge, search)
    return cand_pt[keep], cand_face[keep]


@njit(cache=True)
def _reach_mask(cand_pt, cand_face, pts, centre, extent, nc, bulge, search):
    """_in_reach's test, candidate by candidate."""
    keep = np.empty(len(cand_pt), dtype=np.bool_)
    for c in range(len(cand_pt)):
        keep[c] = _reaches(pts, cand_pt[c], cand_face[c], centre, extent, nc, bulge, search)
    return keep


@njit(cache=True)
def _reaches(pts, p, f, centre, extent, nc, bulge, search):
    d0 = pts[p, 0] - centre[f, 0]
    d1 = pts[p, 1] - centre[f, 1]
    d2 = pts[p, 2] - centre[f, 2]
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) <= extent[f] + search and \
        abs(d0 * nc[f, 0] + d1 * nc[f, 1] + d2 * nc[f, 2]) <= bulge[f] + search


@njit(cache=True)
def _spheres_meet(centre, extent, a, b, search):
    """Whether faces a and b's bounding spheres come within `search` of each other."""
    d0 = centre[a, 0] - centre[b, 0]
    d1 = centre[a, 1] - centre[b, 1]
    d2 = centre[a, 2] - centre[b, 2]
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) <= extent[a] + extent[b] + search


@njit(cache=True)
def _meet_mask(a, b, centre, extent, search):
    """_spheres_meet, pair by pair."""
    keep = np.empty(len(a), dtype=np.bool_)
    for k in range(len(a)):
        keep[k] = _spheres_meet(centre, extent, a[k], b[k], search)
    return keep


@njit(cache=True)
def _listed_mask(cand_pt, cand_face, cand_sface, pts, centre, extent, nc, bulge, search):
    """The fresh search's tests at the present positions on a list's candidates: the slave face's
    bounding sphere within `search` of the master's (surface points; cand_sface -1: an end cap's
    point, which has none) and the point within the master face's reach."""
    keep = np.empty(len(cand_pt), dtype=np.bool_)
    for c in range(len(cand_pt)):
        f, a = cand_face[c], cand_sface[c]
        keep[c] = (a < 0 or _spheres_meet(centre, extent, a, f, search)) and \
            _reaches(pts, cand_pt[c], f, centre, extent, nc, bulge, search)
    return keep


def candidates(surface: ContactSurface, x: np.ndarray, pts: np.ndarray, exclusion: float,
               search: float, cap_arc: np.ndarray | None = None,
               cap_body: np.ndarray | None = None, plane: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(cand_pt, cand_face), sorted by point, then face: slave point (index into pts: the
    surface's nf·nq points, then any end-cap points, (np, 3) mm) and master face of each
    candidate at nodal positions x (n, 3) mm; exclusion, search: mm (Contact); cap_arc, cap_body:
    (k,) the last k points' arc-length coordinates (mm) and fibers (the end caps',
    _cap_candidates), or None; plane: False leaves out the test against the master's mean plane
    (for a CandidateList, which applies it at each use)."""
    s = surface
    box = _face_boxes(x[s.faces], s.kind)
    if not plane:
        box = (box[0], box[1], box[2], np.full(len(box[3]), np.inf))
    cand_pt, cand_face = _face_candidates(s, box, pts, exclusion, search)
    if cap_arc is not None and len(cap_arc):
        first = len(pts) - len(cap_arc)
        cap_pt, cap_face = _cap_candidates(s, box, pts[first:], cap_arc, cap_body, exclusion, search)
        cand_pt, cand_face = np.concatenate([cand_pt, cap_pt + first]), np.concatenate([cand_face, cap_face])
    order = np.lexsort((cand_face, cand_pt))
    return cand_pt[order], cand_face[order]


class CandidateList:
    """`candidates` kept between evaluations (a Verlet list): built with the search distance
    widened by `skin` (mm) and reused while no node of the faces has moved by more than
    skin / 6 since, each use applying the fresh search's own tests at the present positions, so
    that it gives exactly the candidates (and order) a fresh search would.

    Why skin / 6 suffices: with every node moved by at most d, a face's centre moves by at most d
    and its extent changes by at most 2d, and a slave point Σ φ_a x_a moves by at most Λ d, Λ =
    max Σ |φ_a| (3 at the centre of a quad8 face, `lebesgue`); two faces' spheres within
    `search` now were within search + 6d then, and a point within a face's reach now was within
    its sphere widened by (Λ + 3) d then. The list's build leaves out the mean-plane test (a
    face's normal can turn), which each use applies."""

    def __init__(self, surface: ContactSurface, caps: CapPoints | None, exclusion: float,
                 search: float, skin: float):
        """The slave points are the surface's nf·nq, then the caps' (None: none); exclusion,
        search: mm (Contact)."""
        self.surface, self.exclusion, self.search, self.skin = surface, exclusion, search, skin
        self.cap_arc, self.cap_body = (None, None) if caps is None else (caps.arc, caps.body)
        self.nq = surface.weight.shape[1]
        self.n_surface_points = surface.weight.size
        phi, faces = [surface.phi], [surface.faces.ravel()]
        if caps is not None:
            phi.append(caps.phi)
            faces.append(caps.faces.ravel())
        self.nodes = np.unique(np.concatenate(faces))  #: the nodes whose motion is watched
        lebesgue = float(np.abs(np.vstack(phi)).sum(axis=1).max())  # Λ over all slave points
        self.limit = skin / max(6.0, lebesgue + 3.0)  #: mm, the motion up to which it is reused
        self._x0 = None
        self._pt = self._face = self._sface = None
        self.builds = 0  #: how often it was built (a fresh search)
        self.uses = 0

    def empty_at(self, x: np.ndarray) -> bool:
        """Whether the list holds no candidates and the faces have moved by at most its limit
        since it was built (nodal positions x (n, 3) mm): then a fresh search finds none either,
        and the slave points need not be formed (counted as a use)."""
        if self._pt is None or len(self._pt) or not self._valid_at(x[self.nodes]):
            return False
        self.uses += 1
        return True

    def _valid_at(self, xs: np.ndarray) -> bool:
        """Whether the watched nodes, at xs, have moved by at most the limit since the list was
        built (False where it was never built, and at NaN positions)."""
        if self._x0 is None:
            return False
        return float(np.sqrt(((xs - self._x0) ** 2).sum(axis=1)).max()) <= self.limit

    def __call__(self, x: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(cand_pt, cand_face) at nodal positions x (n, 3) mm with slave points pts (np, 3) mm,
        as `candidates` gives them."""
        xs = x[self.nodes]
        if not self._valid_at(xs):  # NaN positions too: searched afresh, which refuses them
            pt, face = candidates(self.surface, x, pts, self.exclusion, self.search + self.skin,
                                  self.cap_arc, self.cap_body, plane=False)
            self._x0 = xs.copy()
            self._pt, self._face = pt, face
            self._sface = np.where(pt < self.n_surface_points, pt // self.nq, -1)
            self.builds += 1
        self.uses += 1
        centre, extent, nc, bulge = _face_boxes(x[self.surface.faces], self.surface.kind)
        keep = _listed_mask(self._pt, self._face, self._sface, pts, centre, extent, nc, bulge, self.search)
        return self._pt[keep], self._face[keep]


def _face_candidates(s: ContactSurface, box, pts: np.ndarray, exclusion: float, search: float):
    """candidates among the surface's own faces and slave points."""
    centre, extent = box[0], box[1]
    pairs = cKDTree(centre).query_pairs(2.0 * extent.max() + search, output_type="ndarray")
    pairs = np.vstack([pairs, pairs[:, ::-1]]) if len(pairs) else np.zeros((0, 2), dtype=np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    within = _meet_mask(a, b, centre, extent, search)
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


def _cap_candidates(s: ContactSurface, box, pts: np.ndarray, arc: np.ndarray, body: np.ndarray,
                    exclusion: float, search: float) -> tuple[np.ndarray, np.ndarray]:
    """(cand_pt, cand_face): slave points pts (k, 3) mm (at arc-length coordinates arc (k,) mm on
    fibers body (k,)) against the surface's faces (their boxes box): the faces within whose reach
    a point lies, less those on its fiber closer than exclusion (mm of arc). The points come in
    groups of one (body, arc) (an end cap): each group's faces are looked up once, from its
    centre."""
    centre, extent = box[0], box[1]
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
    return _in_reach(np.concatenate(out_pt), np.concatenate(out_face), pts, box, search)
