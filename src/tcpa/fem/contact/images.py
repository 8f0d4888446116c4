"""Contact of the helical-periodic cell with its own screw images (docs/model.md, "The
helical-periodic cell": Contact with the images).

In a screw-symmetric state the coil beyond the cell is the cell's own image: the copy n turns on
(n = m + k f: m whole turns, k segments of f = Θ / 2π turns) is

    x_n = R_z(θ_n) x + n (p + δ) e_z,   θ_n = n (2π h + φ),

with x the cell's nodal positions, p the undeformed pitch, δ its change, h = ±1 the handedness and
φ the extra rotation per turn (0 where the rotation is held). The turns above and below (m = ±1)
touch the cell; each is taken with the k = -K … K segments beside it, so that every slave point
near the cell's end faces finds the master faces around its closest point. The cell's outer
surface is the slave surface and the images' the master surface: per cell this counts the
contact with the turn above and with the turn below, which by the symmetry is the two passes of
one interface, as the full coil's two-pass contact counts it per turn.

The penalty law, projection, blending and pair kernels are the full coil's; the images' faces are
blended across the seams between segments (no open sides). Their forces and tangents, which the
kernels give on the image nodes' positions, are carried to the cell's nodes and to (δ, φ) by the
chain rule: y = (x, δ, φ), ∂x_n/∂x = R_z(θ_n), ∂x_n/∂δ = n e_z, ∂x_n/∂φ = n R_z'(θ_n) x, plus the
second derivatives ∂²x_n/∂x∂φ = n R_z'(θ_n) and ∂²x_n/∂φ² = n² R_z''(θ_n) x in the tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..elements import TRI6
from ._kernels import pair_forces
from .pairing import blended_faces, nearest_face
from .penalty import Contact
from .projection import project_candidates
from .search import cross_candidates

__all__ = ["ImageContact", "ImageContactResult", "image_copies"]

def image_copies(reach: float, segment_arc: float) -> int:
    """K: the segments taken on each side of the turns above and below, so that K segment arcs
    (mm) cover reach (mm: the largest face extent twice plus the search distance)."""
    return max(1, math.ceil(reach / segment_arc))


@dataclass
class ImageContactResult:
    """One evaluation: the contact's gradient and Hessian in y = (x (3n), δ, φ), and the
    slave points' gaps and pressures (for the curve and the field files, as ContactResult's)."""

    force: np.ndarray  #: (3n + 2,) ∂E/∂y: N on the cell's nodes, N·mm/mm on δ, N·mm on φ
    rows: np.ndarray  #: the Hessian's COO entries in y (empty without the tangent)
    cols: np.ndarray
    vals: np.ndarray
    near: np.ndarray  #: (k, nd + 2) y-indices of the pairs within the search distance
    energy: float  #: N·mm
    gap: np.ndarray  #: (n_points,) mm per slave point (+inf where no image face is near)
    pass_p: np.ndarray  #: (n_points,) MPa, Σ_f ω_f p(g_f) per slave point
    n_active: int  #: active (slave point, image face) pairs


class ImageContact:
    """Penalty contact of the cell's surface with its images (see the module docstring)."""

    friction = 0.0  #: frictionless (config refuses contact.friction > 0 for the periodic cell)

    def __init__(self, contact: Contact, n_nodes: int, fraction: float, handedness: float,
                 pitch: float, segments: int):
        """contact: the penalty contact of the cell's surface (tcpa.fem.contact.Contact: its
        surface, penalty, search, smoothing and step limit are used); fraction: f = Θ / 2π;
        handedness: ±1; pitch: p (mm); segments: K (image_copies)."""
        self.base = contact
        self.surface = contact.surface
        self.penalty, self.search = contact.penalty, contact.search
        self.smoothing, self.step_limit = contact.smoothing, contact.step_limit
        self.n_nodes, self.fraction, self.h, self.pitch = n_nodes, fraction, handedness, pitch
        self.turns = np.array([m + k * fraction for m in (-1, 1) for k in range(-segments, segments + 1)])
        F = self.surface.faces
        nf = len(F)
        #: master faces: the surface's faces in each copy, indexing (cell, copy 0, copy 1, ...)
        self.mfaces = np.vstack([F + (c + 1) * n_nodes for c in range(len(self.turns))])
        self.m_cell_face = np.tile(np.arange(nf), len(self.turns))
        self.m_copy = np.repeat(np.arange(len(self.turns)), nf)
        self.m_open = np.zeros((len(self.mfaces), 4), dtype=bool)
        self.pt_face, self.pt_q = contact.pt_face, contact.pt_q

    def transforms(self, delta: float, phi: float):
        """Per copy: R_z(θ_n), R_z', R_z'' (c, 3, 3) and the lift n (p + δ) (c,) mm."""
        th = self.turns * (2.0 * math.pi * self.h + phi)
        c, s = np.cos(th), np.sin(th)
        z, o = np.zeros_like(c), np.ones_like(c)
        R = np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], 1)
        dR = np.stack([np.stack([-s, -c, z], -1), np.stack([c, -s, z], -1), np.stack([z, z, z], -1)], 1)
        ddR = np.stack([np.stack([-c, s, z], -1), np.stack([-s, -c, z], -1), np.stack([z, z, z], -1)], 1)
        return R, dR, ddR, self.turns * (self.pitch + delta)

    def evaluate(self, x: np.ndarray, delta: float, phi: float, want_tangent: bool) -> ImageContactResult:
        """Search, project and the penalty forces (and tangent) at the cell's nodal positions x
        (n, 3) mm, pitch change δ (mm) and rotation per turn φ (rad)."""
        s, n = self.surface, self.n_nodes
        R, dR, ddR, lift = self.transforms(delta, phi)
        images = np.einsum("cij,nj->cni", R, x)
        images[:, :, 2] += lift[:, None]
        xall = np.vstack([x, images.reshape(-1, 3)])
        F = s.faces
        nq = s.weight.shape[1]
        pts = self.base.slave_points(x)
        ny = 3 * n + 2
        force = np.zeros(ny)
        pass_p = np.zeros(len(pts))
        e0 = np.zeros(0, dtype=np.int64)
        cand_pt, cand_face = cross_candidates(x[F], xall[self.mfaces], s.kind, nq, pts, self.search)
        nd = 6 * F.shape[1]
        if len(cand_pt) == 0:
            return ImageContactResult(force, e0, e0, np.zeros(0), np.zeros((0, nd + 2), dtype=np.int64),
                                      0.0, np.full(len(pts), np.inf), pass_p, 0)
        g, xi, eta, inside = project_candidates(xall, F, s.phi, self.pt_face, self.pt_q, self.mfaces,
                                                s.kind, cand_pt, cand_face)
        if s.kind != TRI6:
            use, gap, beta = blended_faces(g, xi, eta, cand_pt, cand_face, self.m_open, len(pts),
                                           self.search)
        else:
            use, gap, beta = nearest_face(g, xi, eta, inside, cand_pt, len(pts))
        near = use[g[use] < self.search] if want_tangent else use[:0]
        near_idx = np.unique(self._y_index(self.pt_face[cand_pt[near]], cand_face[near]), axis=0) \
            if len(near) else np.zeros((0, nd + 2), dtype=np.int64)
        act = use[g[use] < self.smoothing]
        p = cand_pt[act]
        a_sf, a_mf = self.pt_face[p], cand_face[act]
        na = len(act)
        if na == 0:
            return ImageContactResult(force, e0, e0, np.zeros(0), near_idx, 0.0, gap, pass_p, 0)
        fe = np.zeros((na, nd))
        Ke = np.zeros((na, nd, nd)) if want_tangent else np.zeros((1, 1, 1))
        wp = np.zeros(na)
        energy = pair_forces(xall, F, self.mfaces, s.kind, a_sf, a_mf, s.phi[self.pt_q[p]],
                             s.weight[a_sf, self.pt_q[p]], np.stack([xi[act], eta[act]], axis=1),
                             self.penalty, self.smoothing, beta, self.m_open, want_tangent, fe, Ke, wp,
                             0.0, 0.0, np.zeros((na, 2)), np.zeros(na, dtype=np.bool_),
                             np.zeros((na, 2)), np.zeros(na, dtype=np.bool_), np.zeros(na))
        np.add.at(pass_p, p, wp)
        # the chain rule to y = (x, δ, φ)
        half = nd // 2
        c = self.m_copy[a_mf]
        nt = self.turns[c]
        Rc, dRc = R[c], dR[c]
        xj = x[F[self.m_cell_face[a_mf]]]  # (na, nm, 3): the master nodes' cell positions
        v_phi = nt[:, None, None] * np.einsum("pij,paj->pai", dRc, xj)  # ∂x_m/∂φ
        fm = fe[:, half:].reshape(na, -1, 3)
        L = np.zeros((na, nd, nd + 2))
        L[:, :half, :half] = np.eye(half)
        nm = fm.shape[1]
        for b in range(nm):
            L[:, half + 3 * b: half + 3 * b + 3, half + 3 * b: half + 3 * b + 3] = Rc
        L[:, half + 2::3, nd] = nt[:, None]
        L[:, half:, nd + 1] = v_phi.reshape(na, -1)
        gy = np.einsum("pa,pab->pb", fe, L)
        idx = self._y_index(a_sf, a_mf)
        np.add.at(force, idx.ravel(), gy.ravel())
        rows = cols = vals = np.zeros(0)
        if want_tangent:
            H = np.matmul(np.matmul(L.transpose(0, 2, 1), Ke), L)
            # the images' second derivatives: ∂²x_m/∂x_j∂φ = n R', ∂²x_m/∂φ² = n² R'' x_j
            gxphi = nt[:, None, None] * np.einsum("pai,pij->paj", fm, dRc)  # (na, nm, 3)
            H[:, half:nd, nd + 1] += gxphi.reshape(na, -1)
            H[:, nd + 1, half:nd] += gxphi.reshape(na, -1)
            H[:, nd + 1, nd + 1] += nt ** 2 * np.einsum("pai,pij,paj->p", fm, ddR[c], xj)
            rows = np.repeat(idx, nd + 2, axis=1).ravel()
            cols = np.tile(idx, (1, nd + 2)).ravel()
            vals = H.ravel()
        return ImageContactResult(force, rows, cols, vals, near_idx, float(energy), gap, pass_p, na)

    def _y_index(self, sf: np.ndarray, mf: np.ndarray) -> np.ndarray:
        """(k, nd + 2) y-indices of the pairs' slave nodes, master nodes (the cell's) and (δ, φ)."""
        F, n = self.surface.faces, self.n_nodes
        nodes = np.hstack([F[sf], F[self.m_cell_face[mf]]])
        dofs = (3 * nodes[:, :, None] + np.arange(3)).reshape(len(sf), -1)
        return np.hstack([dofs, np.full((len(sf), 1), 3 * n), np.full((len(sf), 1), 3 * n + 1)])

    # the curve's and the field files' contact measures, as the full coil's
    def nodal_fields(self, result, n_nodes: int):
        return self.base.nodal_fields(result, n_nodes)

    def pressure(self, result) -> np.ndarray:
        return self.base.pressure(result)

    def total_force(self, result) -> float:
        """N, Σ ω p dA over the cell's slave points, per turn (÷ f): the full coil's measure for
        one of its turns."""
        return self.base.total_force(result) / self.fraction
