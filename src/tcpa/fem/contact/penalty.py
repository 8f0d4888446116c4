"""Penalty self-contact on a ContactSurface: the public `Contact` and its `ContactResult`
(docs/model.md, "Contact between turns").

An evaluation searches the candidates (tcpa.fem.contact.search), projects them
(tcpa.fem.contact.projection), picks the pairs that carry each slave point (blended quad faces or
the nearest tri6 face, tcpa.fem.contact.pairing), and for the pairs with g < δ computes the
forces and tangents (the private kernels). With both surfaces slave and master each contact is
counted from both sides: the contact pressure is twice one pass's (weighted) p, and the total
contact force the sum of ω p dA over all pairs.

With Coulomb friction (friction = μ > 0) each active pair (slave point, master face) carries an
anchor: the master face's point ξ_a it stuck to at the last converged state, kept in `Anchors`
(tcpa.fem.assembly.State.history) and renewed by `Contact.commit` after every converged
increment (the return map: a slipping point's anchor follows it to within μ p / ε_T). A pair
without an anchor (it came into contact during the increment) carries no friction until then.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..elements import TRI6
from ._kernels import pair_forces
from .pairing import blended_faces, nearest_face
from .projection import project_candidates
from .search import CandidateList
from .surface import CapPoints, ContactSurface

__all__ = ["Anchors", "Contact", "ContactResult"]


@dataclass(frozen=True)
class Anchors:
    """Friction history: per (slave point, master face) pair in contact at the last converged
    state, its anchor on the master face."""

    keys: np.ndarray  #: (k,) int64, sorted: slave point · n_master_faces + master face
    xi: np.ndarray  #: (k, 2) the anchor's face coordinates (ξ_a, η_a)

    @classmethod
    def empty(cls) -> "Anchors":
        return cls(np.zeros(0, dtype=np.int64), np.zeros((0, 2)))

    def lookup(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(xi (n, 2), has (n,) bool): the anchors of the pairs with these keys."""
        if len(self.keys) == 0:
            return np.zeros((len(keys), 2)), np.zeros(len(keys), dtype=bool)
        i = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
        has = self.keys[i] == keys
        return np.where(has[:, None], self.xi[i], 0.0), has


@dataclass
class ContactResult:
    """The active pairs of one state, with their element-like arrays."""

    sf: np.ndarray  #: (na,) slave face of each active pair (indexing Contact.slave_faces)
    mf: np.ndarray  #: (na,) master face
    fe: np.ndarray  #: (na, 3(ns+nm)) N
    Ke: np.ndarray | None
    energy: float  #: N·mm
    gap: np.ndarray  #: (n_points,) mm, each slave point's gap (+inf where no master face is near;
    #: quad8/9: the blend-weighted mean of its faces' gaps)
    near_pairs: np.ndarray  #: (k, 2) (slave face, master face) with a gap below the search
    #: distance (only evaluated with the tangent: they join the sparse pattern when a pair with
    #: force is missing from it)
    pass_p: np.ndarray  #: (n_points,) MPa, one pass's pressure at each slave point, Σ_f ω_f p(g_f)
    point: np.ndarray  #: (na,) the slave point of each active pair (a point may pair with several
    #: faces where they blend)
    anchor: np.ndarray | None = None  #: (na, 2) with friction: each pair's anchor after the
    #: return map (its ξ* where it had none)
    slip: np.ndarray | None = None  #: (na,) bool, with friction: the pair slips
    pass_t: np.ndarray | None = None  #: (n_points,) MPa, with friction: one pass's friction
    #: traction at each slave point, Σ_f ω_f |τ_f|


class Contact:
    """Penalty self-contact on a ContactSurface (see the module docstring)."""

    def __init__(self, surface: ContactSurface, penalty: float, exclusion: float, search: float,
                 smoothing: float = 0.0, step_limit: float = np.inf, caps: CapPoints | None = None,
                 friction: float = 0.0, tangential_penalty: float | None = None):
        """penalty: ε_N, N/mm³; exclusion: mm of arc on one fiber within which faces never pair;
        search: mm, how far beyond a face's extent candidates are looked for; smoothing: δ, mm;
        step_limit: mm, the deepest penetration one Newton step may create (tcpa.solve.newton
        shortens steps beyond it; inf: no limit); caps: the end caps' slave points (slave only:
        against the surface's faces), or None; friction: Coulomb's μ (0: frictionless);
        tangential_penalty: ε_T, N/mm³ (default ε_N): a sticking point slips back by at most
        μ p / ε_T.

        The slave points are the surface's nf·nq (face by face) followed by the caps'; a point's
        slave face indexes `slave_faces` (the surface's faces, then one padded cap face per cap
        point) and its shape functions are row `pt_q` of `slave_phi`."""
        self.surface, self.penalty, self.exclusion, self.search = surface, penalty, exclusion, search
        self.smoothing = max(smoothing, 1e-12)
        self.step_limit = step_limit
        self.friction = float(friction)
        self.tangential_penalty = float(penalty if tangential_penalty is None else tangential_penalty)
        s = surface
        nf, nq = s.weight.shape
        self.caps = caps if caps is not None and len(caps.weight) else None
        nc = 0 if self.caps is None else len(self.caps.weight)
        self.pt_face = np.concatenate([np.repeat(np.arange(nf), nq), nf + np.arange(nc)])
        self.pt_q = np.concatenate([np.tile(np.arange(nq), nf), nq + np.arange(nc)])
        if self.caps is None:
            self.slave_faces, self.slave_phi, self.pt_weight = s.faces, s.phi, s.weight.ravel()
        else:
            self.slave_faces = np.vstack([s.faces, self.caps.faces])
            self.slave_phi = np.vstack([s.phi, self.caps.phi])
            self.pt_weight = np.concatenate([s.weight.ravel(), self.caps.weight])
        # the candidates are searched afresh only once the faces have moved by a sixth of the
        # search distance (CandidateList; the same candidates as a search at every evaluation)
        self._candidates = CandidateList(s, self.caps, exclusion, search, skin=search)
        # the last evaluation's positions and what its search and projection found there: an
        # evaluation at the same positions (Newton's tangent at the trial state it has just
        # evaluated, a converged state's measures) computes only the pair forces anew
        self._projected: tuple | None = None
        self.seconds = 0.0  #: s, wall time spent in evaluate (searches, projections, pair forces)

    def slave_points(self, x: np.ndarray) -> np.ndarray:
        """(nf·nq + caps, 3) current slave point positions (mm)."""
        pts = np.einsum("qa,fak->fqk", self.surface.phi, x[self.surface.faces]).reshape(-1, 3)
        if self.caps is None:
            return pts
        return np.vstack([pts, np.einsum("pa,pak->pk", self.caps.phi, x[self.caps.faces])])

    def evaluate(self, x: np.ndarray, want_tangent: bool, history: Anchors | None = None) -> ContactResult:
        """Search, project and, for the penetrating points, forces (and tangents) at the current
        nodal positions x (n, 3) mm; history: the friction anchors of the last converged state
        (with friction; None: no pair has one). Its wall time is added to `seconds`."""
        t0 = time.perf_counter()
        try:
            return self._evaluate(x, want_tangent, history)
        finally:
            self.seconds += time.perf_counter() - t0

    def _project(self, x: np.ndarray):
        """(cand_pt, cand_face, g, ξ*, η*, use, gap, β) at nodal positions x (n, 3) mm: the search's
        candidates, their projections and the pairs that carry each slave point (use, with each
        point's gap and the blend width); only the candidates where none is near. Those of the
        last call when x is the same to the bit (the same arrays a fresh search would give: the
        candidate list's state depends on the positions alone)."""
        last = self._projected
        if last is not None and last[0].dtype == x.dtype and np.array_equal(last[0], x):
            return last[1]
        if self._candidates.empty_at(x):  # no pair near, as at the last search
            cand_pt = cand_face = np.zeros(0, dtype=np.int64)
        else:
            cand_pt, cand_face = self._candidates(x, self.slave_points(x))
        if len(cand_pt) == 0:
            found = (cand_pt, cand_face)
        else:
            s = self.surface
            g, xi, eta, inside = project_candidates(x, self.slave_faces, self.slave_phi, self.pt_face,
                                                    self.pt_q, s.faces, s.kind, cand_pt, cand_face)
            n_pts = len(self.pt_face)
            if s.kind != TRI6:
                use, gap, beta = blended_faces(g, xi, eta, cand_pt, cand_face, s.open_side, n_pts,
                                               self.search)
            else:
                use, gap, beta = nearest_face(g, xi, eta, inside, cand_pt, n_pts)
            for a in (g, xi, eta, use, gap):  # shared by the results made from them
                a.setflags(write=False)
            found = (cand_pt, cand_face, g, xi, eta, use, gap, beta)
        self._projected = (x.copy(), found)
        return found

    def _evaluate(self, x: np.ndarray, want_tangent: bool, history: Anchors | None) -> ContactResult:
        s = self.surface
        F = s.faces
        n_pts = len(self.pt_face)
        found = self._project(x)
        cand_pt = found[0]
        pass_p = np.zeros(n_pts)
        empty = np.zeros(0, dtype=np.int64)
        nd = 6 * F.shape[1]
        if len(cand_pt) == 0:
            return ContactResult(empty, empty, np.zeros((0, nd)), np.zeros((0, nd, nd)) if want_tangent
                                 else None, 0.0, np.full(n_pts, np.inf),
                                 np.zeros((0, 2), dtype=np.int64), pass_p, empty,
                                 np.zeros((0, 2)) if self.friction > 0 else None,
                                 np.zeros(0, dtype=bool) if self.friction > 0 else None,
                                 np.zeros(n_pts) if self.friction > 0 else None)
        _, cand_face, g, xi, eta, use, gap, beta = found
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
        mu = self.friction
        anchor, has = (history or Anchors.empty()).lookup(p * len(F) + a_mf) if mu > 0 else \
            (np.zeros((len(act), 2)), np.zeros(len(act), dtype=bool))
        anchor_out, slip = np.zeros((len(act), 2)), np.zeros(len(act), dtype=bool)
        wt, pass_t = np.zeros(len(act)), np.zeros(n_pts)
        if len(act):
            energy = pair_forces(x, self.slave_faces, F, s.kind, a_sf, a_mf,
                                 self.slave_phi[self.pt_q[p]], self.pt_weight[p],
                                 np.stack([xi[act], eta[act]], axis=1),
                                 self.penalty, self.smoothing, beta, s.open_side, want_tangent, fe,
                                 Ke, wp, mu, self.tangential_penalty, anchor, has, anchor_out, slip,
                                 wt)
            np.add.at(pass_p, p, wp)
            np.add.at(pass_t, p, wt)
        return ContactResult(a_sf, a_mf, fe, Ke if want_tangent else None, energy, gap, near_pairs,
                             pass_p, p, anchor_out if mu > 0 else None, slip if mu > 0 else None,
                             pass_t if mu > 0 else None)

    def commit(self, x: np.ndarray, history: Anchors | None) -> Anchors | None:
        """The friction anchors after a converged increment at nodal positions x (n, 3) mm, from
        the last ones: every pair in contact keeps its anchor (stick) or moves it by the return
        map (slip); new pairs are anchored where they are; pairs no longer in contact drop theirs.
        None when frictionless."""
        if self.friction <= 0.0:
            return None
        r = self.evaluate(x, False, history)
        keys = r.point * len(self.surface.faces) + r.mf
        order = np.argsort(keys)
        return Anchors(keys[order], r.anchor[order])

    def nodal_fields(self, result: ContactResult, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
        """Point data for the fields file: at each surface node the smallest gap (mm) and the
        largest contact pressure (MPa) of the slave points of its faces; NaN off the surface
        (the end caps included) and, for the gap, where no master face is within the search
        distance."""
        nf, nq = self.surface.weight.shape
        g = np.where(np.isfinite(result.gap), result.gap, np.nan)[:nf * nq].reshape(nf, nq)
        p = self.pressure(result)[:nf * nq].reshape(nf, nq)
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
        return float((result.pass_p * self.pt_weight).sum())

    def friction_force(self, result: ContactResult) -> float:
        """N, total friction force: Σ ω |τ| dA over the pairs of both surfaces (0 frictionless);
        at most μ times total_force, equal to it where every pair slips."""
        return 0.0 if result.pass_t is None else float((result.pass_t * self.pt_weight).sum())
