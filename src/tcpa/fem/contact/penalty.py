"""Penalty self-contact on a ContactSurface: the public `Contact` and its `ContactResult`
(docs/model.md, "Contact between turns").

An evaluation searches the candidates (tcpa.fem.contact.search), projects them
(tcpa.fem.contact.projection), picks the pairs that carry each slave point (blended quad faces or
the nearest tri6 face, tcpa.fem.contact.pairing), and for the pairs with g < δ computes the
forces and tangents (the private kernels). With both surfaces slave and master each contact is
counted from both sides: the contact pressure is twice one pass's (weighted) p, and the total
contact force the sum of ω p dA over all pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..elements import TRI6
from ._kernels import pair_forces
from .pairing import blended_faces, nearest_face
from .projection import project_candidates
from .search import candidates
from .surface import ContactSurface

__all__ = ["Contact", "ContactResult"]


@dataclass
class ContactResult:
    """The active pairs of one state, with their element-like arrays."""

    sf: np.ndarray  #: (na,) slave face of each active pair
    mf: np.ndarray  #: (na,) master face
    fe: np.ndarray  #: (na, 3(ns+nm)) N
    Ke: np.ndarray | None
    energy: float  #: N·mm
    gap: np.ndarray  #: (n_points,) mm, each slave point's gap (+inf where no master face is near;
    #: quad8/9: the blend-weighted mean of its faces' gaps)
    near_pairs: np.ndarray  #: (k, 2) (slave face, master face) with a gap below the search
    #: distance (only evaluated with the tangent: they are for the sparse pattern)
    pass_p: np.ndarray  #: (n_points,) MPa, one pass's pressure at each slave point, Σ_f ω_f p(g_f)
    point: np.ndarray  #: (na,) the slave point of each active pair (a point may pair with several
    #: faces where they blend)


class Contact:
    """Penalty self-contact on a ContactSurface (see the module docstring)."""

    def __init__(self, surface: ContactSurface, penalty: float, exclusion: float, search: float,
                 smoothing: float = 0.0, step_limit: float = np.inf):
        """penalty: ε_N, N/mm³; exclusion: mm of arc on one fiber within which faces never pair;
        search: mm, how far beyond a face's extent candidates are looked for; smoothing: δ, mm;
        step_limit: mm, the deepest penetration one Newton step may create (tcpa.solve.newton
        shortens steps beyond it; inf: no limit)."""
        self.surface, self.penalty, self.exclusion, self.search = surface, penalty, exclusion, search
        self.smoothing = max(smoothing, 1e-12)
        self.step_limit = step_limit
        s = surface
        nf, nq = s.weight.shape
        self.pt_face = np.repeat(np.arange(nf), nq)
        self.pt_q = np.tile(np.arange(nq), nf)

    def slave_points(self, x: np.ndarray) -> np.ndarray:
        """(nf·nq, 3) current slave point positions (mm)."""
        return np.einsum("qa,fak->fqk", self.surface.phi, x[self.surface.faces]).reshape(-1, 3)

    def evaluate(self, x: np.ndarray, want_tangent: bool) -> ContactResult:
        """Search, project and, for the penetrating points, forces (and tangents) at the current
        nodal positions x (n, 3) mm."""
        s = self.surface
        F = s.faces
        pts = self.slave_points(x)
        cand_pt, cand_face = candidates(s, x, pts, self.exclusion, self.search)
        pass_p = np.zeros(len(pts))
        empty = np.zeros(0, dtype=np.int64)
        nd = 6 * F.shape[1]
        if len(cand_pt) == 0:
            return ContactResult(empty, empty, np.zeros((0, nd)), np.zeros((0, nd, nd)) if want_tangent
                                 else None, 0.0, np.full(len(pts), np.inf),
                                 np.zeros((0, 2), dtype=np.int64), pass_p, empty)
        g, xi, eta, inside = project_candidates(x, F, s.phi, self.pt_face, self.pt_q, F, s.kind,
                                                cand_pt, cand_face)
        if s.kind != TRI6:
            use, gap, beta = blended_faces(g, xi, eta, cand_pt, cand_face, s.open_side, len(pts),
                                           self.search)
        else:
            use, gap, beta = nearest_face(g, xi, eta, inside, cand_pt, len(pts))
        near = use[g[use] < self.search] if want_tangent else use[:0]  # for the sparse pattern
        near_pairs = np.unique(np.stack([self.pt_face[cand_pt[near]], cand_face[near]], axis=1), axis=0) \
            if len(near) else np.zeros((0, 2), dtype=np.int64)
        act = use[g[use] < self.smoothing]
        p = cand_pt[act]
        a_sf, a_mf = self.pt_face[p], cand_face[act]
        fe = np.zeros((len(act), nd))
        Ke = np.zeros((len(act), nd, nd)) if want_tangent else np.zeros((1, 1, 1))
        wp = np.zeros(len(act))
        energy = 0.0
        if len(act):
            energy = pair_forces(x, F, F, s.kind, a_sf, a_mf, s.phi[self.pt_q[p]],
                                 s.weight[a_sf, self.pt_q[p]], np.stack([xi[act], eta[act]], axis=1),
                                 self.penalty, self.smoothing, beta, s.open_side, want_tangent, fe,
                                 Ke, wp)
            np.add.at(pass_p, p, wp)
        return ContactResult(a_sf, a_mf, fe, Ke if want_tangent else None, energy, gap, near_pairs,
                             pass_p, p)

    def nodal_fields(self, result: ContactResult, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
        """Point data for the fields file: at each surface node the smallest gap (mm) and the
        largest contact pressure (MPa) of the slave points of its faces; NaN off the surface
        and, for the gap, where no master face is within the search distance."""
        nf, nq = self.surface.weight.shape
        g = np.where(np.isfinite(result.gap), result.gap, np.nan).reshape(nf, nq)
        p = self.pressure(result).reshape(nf, nq)
        g_face = np.where(np.isnan(g).all(axis=1), np.inf, np.nanmin(np.where(np.isnan(g), np.inf, g), axis=1))
        p_face = p.max(axis=1)
        F = self.surface.faces
        gap_n = np.full(n_nodes, np.inf)
        p_n = np.full(n_nodes, -np.inf)
        np.minimum.at(gap_n, F.ravel(), np.repeat(g_face, F.shape[1]))
        np.maximum.at(p_n, F.ravel(), np.repeat(p_face, F.shape[1]))
        gap_n[~np.isfinite(gap_n)] = np.nan
        p_n[~np.isfinite(p_n)] = np.nan
        return gap_n, p_n

    def pressure(self, result: ContactResult) -> np.ndarray:
        """MPa, contact pressure at each slave point: both passes, 2 Σ_f ω_f p(g_f)."""
        return 2.0 * result.pass_p

    def total_force(self, result: ContactResult) -> float:
        """N, total contact force: Σ ω p(g) dA over the pairs of both surfaces."""
        return float((result.pass_p * self.surface.weight.ravel()).sum())
