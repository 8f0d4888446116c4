"""The helical-periodic cell: a short segment of an infinitely long coil whose two end faces are
tied by the coil's screw symmetry (docs/model.md, "The helical-periodic cell").

The segment spans the coil angle Θ (rad) and rises Θ p / 2π. Its back face is its front face
turned by Θ about the coil axis and lifted; in a screw-symmetric deformation each back node
follows its front partner the same way:

    u_back = Q u_front + f δ e_z,   Q = R_z(h Θ),   f = Θ / 2π,

with δ (mm) the change of the pitch, one global unknown whose conjugate is the axial force F:
the potential is W(u) − F f δ. The rotation of the coil about its axis per segment is held (Q
is the undeformed screw's), as the clamped and guided ends of a real muscle hold it. Two rigid
motions remain (a translation along and a rotation about the axis); one node of the front face
on the fiber's axis, at (R, 0, 0), has its u_y (circumferential there) and u_z held.

The constraint is linear, so the reduced system is Tᵀ K T with a constant T; the product is
mapped once onto a fixed sparse pattern (its values are one sparse matrix–vector product per
assembly).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .assembly import Assembled, QuadratureBlock, State, Structure, SymmetricPart, csr_view

__all__ = ["PeriodicStructure", "RotatingPeriodicStructure", "rotation_z", "screw_partners"]


def screw_partners(nodes: np.ndarray, front: np.ndarray, back: np.ndarray, Q: np.ndarray,
                   rise: float) -> np.ndarray:
    """For every back-face node, its front-face partner i with X_back = Q X_i + rise e_z."""
    image = nodes[front] @ Q.T + np.array([0.0, 0.0, rise])
    dist, k = cKDTree(image).query(nodes[back])
    scale = float(np.abs(nodes).max())
    if dist.max() > 1e-9 * scale or len(np.unique(k)) != len(back):
        raise ValueError(f"periodic cell: the end faces do not match node to node (largest "
                         f"mismatch {dist.max():.3g} mm)")
    return front[k]


class PeriodicStructure:
    """The cell's constrained system in the reduced unknowns: the displacements of every node
    but the back face's, then δ (mm, the change of the pitch). A `State` holds every node's
    displacement (the back face's placed by `apply_reference`) and δ as u_ref[2]."""

    n_globals = 1  #: global unknowns after the nodal ones: δ

    def __init__(self, nodes: np.ndarray, blocks: list[QuadratureBlock], front: np.ndarray,
                 back: np.ndarray, Q: np.ndarray, fraction: float, rise: float, gauge_node: int,
                 gradient_split: bool = False, hold_pitch: bool = False,
                 gauge: tuple[tuple[int, int], ...] | None = None, contact=None):
        """fraction: f = Θ / 2π (1 for a straight segment); rise: the segment's undeformed rise
        (mm); gauge_node: the reference node (the front face's centre); gauge: the (node,
        component) pairs held against the rigid motions the constraint leaves (default u_y, u_z
        of gauge_node); hold_pitch: δ held (isometric); contact: the cell's contact with its
        images (tcpa.fem.contact.ImageContact) or None. Its pairs join the sparse pattern as
        they come near (the pattern only grows)."""
        n = len(nodes)
        self.nodes, self.blocks, self.Q, self.fraction = nodes, blocks, np.asarray(Q, float), fraction
        self.symmetric = not gradient_split
        self.contact = contact
        self._contact_seconds = 0.0
        self._symmetric_part = SymmetricPart()
        self._extra_keys = np.zeros(0, dtype=np.int64)  # reduced (row · n_dofs + col) from contact
        self.gauge_node = gauge_node
        self.reference_point = nodes[gauge_node].copy()
        #: held 'reference' DOFs, in the rigid end's layout: only index 2 (δ) can be free
        self.fixed_ref = np.array([True, True, hold_pitch, True, True, True])
        self.back = np.asarray(back)
        self.partner = screw_partners(nodes, np.asarray(front), self.back, self.Q, rise)
        keep = np.ones(n, dtype=bool)
        keep[self.back] = False
        self.free_nodes = np.flatnonzero(keep)
        red = -np.ones(n, dtype=np.int64)
        red[self.free_nodes] = np.arange(len(self.free_nodes))
        self.rp = 3 * len(self.free_nodes)  #: δ's index
        self.n_dofs = self.rp + self.n_globals
        self.rise = rise
        self._red = red
        # the unconstrained body: every node free, the (unused) reference point held
        self.full = Structure(nodes, blocks, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
                              np.zeros(3), np.ones(6, dtype=bool), gradient_split)
        self.T = self._transformation(red)
        gauge = gauge if gauge is not None else ((gauge_node, 1), (gauge_node, 2))
        held = [3 * red[node] + k for node, k in gauge] + ([self.rp] if hold_pitch else [])
        self.held = np.array(held, dtype=np.int64)
        self._pattern()

    def _transformation(self, red: np.ndarray) -> sp.csr_matrix:
        """T: full DOFs (3 per node, then the unused reference point's 6) from the reduced (a
        subclass adds columns: sp.csr_matrix with shape (full, n_dofs))."""
        rows, cols, vals = [], [], []
        f = self.free_nodes
        for k in range(3):
            rows.append(3 * f + k)
            cols.append(3 * red[f] + k)
            vals.append(np.ones(len(f)))
        p = red[self.partner]
        for a in range(3):
            for b in range(3):
                # a rotation about z: the horizontal 2×2 block and zz (kept even where zero, so
                # that the structure holds any rotation angle)
                if (a < 2 and b < 2) or (a == b == 2) or self.Q[a, b] != 0.0:
                    rows.append(3 * self.back + a)
                    cols.append(3 * p + b)
                    vals.append(np.full(len(p), self.Q[a, b]))
        rows.append(3 * self.back + 2)
        cols.append(np.full(len(self.back), self.rp))
        vals.append(np.full(len(self.back), self.fraction))
        rows, cols, vals = self._extra_columns(rows, cols, vals)
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(self.full.n_dofs, self.n_dofs))

    def _extra_columns(self, rows, cols, vals):
        return rows, cols, vals

    def _pattern(self) -> None:
        """The reduced pattern of Tᵀ K T and the sparse map A with K_red.data = A @ K.data."""
        full, T = self.full, self.T
        width = int(np.diff(T.indptr).max())
        Tcol = -np.ones((T.shape[0], width), dtype=np.int64)
        Tval = np.zeros((T.shape[0], width))
        for i in range(T.shape[0]):
            lo, hi = T.indptr[i], T.indptr[i + 1]
            Tcol[i, : hi - lo], Tval[i, : hi - lo] = T.indices[lo:hi], T.data[lo:hi]
        ri = np.repeat(np.arange(full.n_dofs), np.diff(full.indptr))
        cj = full.indices
        s = np.arange(len(cj))
        P, Qc, S, V = [], [], [], []
        for a in range(width):
            for b in range(width):
                p, q = Tcol[ri, a], Tcol[cj, b]
                ok = (p >= 0) & (q >= 0)
                P.append(p[ok]), Qc.append(q[ok]), S.append(s[ok]), V.append((Tval[ri, a] * Tval[cj, b])[ok])
        P, Qc, S, V = map(np.concatenate, (P, Qc, S, V))
        key = P * self.n_dofs + Qc
        uniq = np.union1d(key, self._extra_keys)
        inverse = np.searchsorted(uniq, key)
        self.indices = (uniq % self.n_dofs).astype(np.int64)
        rows = uniq // self.n_dofs
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=self.n_dofs))]).astype(np.int64)
        self.nnz = len(uniq)
        self._A = sp.csr_matrix((V, (inverse, S)), shape=(self.nnz, full.nnz))
        up = self.indices >= rows
        self._upper = np.flatnonzero(up)
        self._upper_indices = self.indices[up]
        self._upper_indptr = np.concatenate([[0], np.cumsum(np.bincount(rows[up], minlength=self.n_dofs))])
        self._Tt = T.T.tocsr()
        self._keys = uniq
        is_held = np.zeros(self.n_dofs, dtype=bool)
        is_held[self.held] = True
        self._held_pos = np.flatnonzero(is_held[rows] | is_held[self.indices])
        self._held_diag = np.flatnonzero(is_held[rows] & (rows == self.indices))

    # ------------------------------------------------------------------ kinematics
    def apply_reference(self, state: State) -> None:
        """Place the back face from its front partners and δ (= state.u_ref[2])."""
        state.u[self.back] = state.u[self.partner] @ self.Q.T + np.array([0.0, 0.0, self.fraction * state.u_ref[2]])

    def update(self, state: State, du: np.ndarray, step: float = 1.0) -> State:
        new = state.copy()
        d = step * du
        new.u[self.free_nodes] += d[: self.rp].reshape(-1, 3)
        new.u_ref[2] += d[self.rp]
        self.apply_reference(new)
        return new

    # ------------------------------------------------------------------ contact with the images
    def globals_of(self, state: State) -> tuple[float, float]:
        """(δ mm, φ rad per turn) of a state: φ is 0 where the rotation is held."""
        return float(state.u_ref[2]), 0.0

    def contact_state(self, state: State):
        """The image contact's result of a state (gaps, pressures), or None without contact."""
        return self._contact(state, False)

    @property
    def contact_seconds(self) -> float:
        """s, wall time the contact with the images has taken so far: its evaluations and
        their tangents in the reduced unknowns, the pattern's growth included; 0 without."""
        return self._contact_seconds

    def _contact(self, state: State, want_tangent: bool):
        if self.contact is None:
            return None
        t0 = time.perf_counter()
        delta, phi = self.globals_of(state)
        cr = self.contact.evaluate(self.nodes + state.u, delta, phi, want_tangent)
        self._contact_seconds += time.perf_counter() - t0
        return cr

    def _with_contact(self, a: Assembled, cr) -> tuple[np.ndarray, float, float]:
        """The full residual with the contact's nodal forces added, the energy and the smallest
        gap."""
        if cr is None:
            return a.residual, a.energy, np.inf
        r_full = a.residual.copy()
        r_full[: 3 * len(self.nodes)] += cr.force[:-2]
        finite = cr.gap[np.isfinite(cr.gap)]
        return r_full, a.energy + cr.energy, float(finite.min()) if len(finite) else np.inf

    def _contact_globals(self, r: np.ndarray, cr) -> None:
        """Add the contact's forces on δ (and φ) to the reduced residual r."""
        if cr is not None:
            r[self.rp] += cr.force[-2]
            if self.n_globals > 1:
                r[self.rp + 1] += cr.force[-1]

    def _contact_tangent(self, cr, J: sp.csr_matrix):
        """The contact's tangent in the reduced unknowns, (rows, cols, vals) = Jaᵀ H Ja with Ja =
        ∂y/∂q (y = (x, δ, φ)); the pattern first grows to hold the pairs within the search
        distance."""
        t0 = time.perf_counter()
        n3 = 3 * len(self.nodes)
        ny = n3 + 2
        g_rows = [self.rp] + ([self.rp + 1] if self.n_globals > 1 else [])
        G = sp.csr_matrix((np.ones(len(g_rows)), (np.arange(len(g_rows)), g_rows)),
                          shape=(2, self.n_dofs))
        Ja = sp.vstack([J[:n3], G]).tocsr()
        H = sp.csr_matrix((cr.vals, (cr.rows, cr.cols)), shape=(ny, ny))
        P = (Ja.T @ H @ Ja).tocoo()
        keys = [P.row.astype(np.int64) * self.n_dofs + P.col]
        if len(cr.near):
            k = cr.near.shape[1]
            S = sp.csr_matrix((np.ones(cr.near.size * k), (np.repeat(cr.near, k, axis=1).ravel(),
                                                            np.tile(cr.near, (1, k)).ravel())), shape=(ny, ny))
            Js = Ja.copy()
            Js.data = np.ones_like(Js.data)
            Ps = (Js.T @ S @ Js).tocoo()
            keys.append(Ps.row.astype(np.int64) * self.n_dofs + Ps.col)
        self._grow(np.concatenate(keys))
        self._contact_seconds += time.perf_counter() - t0
        return P.row, P.col, P.data

    def _grow(self, keys: np.ndarray) -> None:
        """Add the reduced entries keys (row · n_dofs + col) to the pattern where it lacks them."""
        new = np.setdiff1d(keys, self._keys)
        if len(new):
            self._extra_keys = np.union1d(self._extra_keys, new)
            self._pattern()

    @property
    def pattern_keys(self) -> np.ndarray:
        """The reduced entries (row · n_dofs + col) the pattern grew by for contact."""
        return self._extra_keys.copy()

    def restore_pattern(self, keys: np.ndarray) -> None:
        """Grow the pattern by the entries of pattern_keys (a resumed run's pattern is then the
        uninterrupted run's)."""
        self._grow(np.asarray(keys, dtype=np.int64))

    def _positions(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """The pattern's positions of reduced entries (rows, cols)."""
        keys = rows.astype(np.int64) * self.n_dofs + cols
        pos = np.searchsorted(self._keys, keys)
        if (pos >= len(self._keys)).any() or (self._keys[np.minimum(pos, len(self._keys) - 1)] != keys).any():
            raise AssertionError("periodic cell: a tangent entry outside the pattern")
        return pos

    # ------------------------------------------------------------------ assembly
    def assemble(self, state: State, C, Eth, ref_force: np.ndarray, want_tangent: bool = True) -> Assembled:
        """Reduced residual and (if asked) tangent data on the pattern; ref_force[2] is the axial
        force F (N), whose work is F f δ."""
        a = self.full.assemble(state, C, Eth, np.zeros(3), want_tangent)
        cr = self._contact(state, want_tangent)
        r_full, energy, gap = self._with_contact(a, cr)
        r = self._Tt @ r_full
        self._contact_globals(r, cr)
        F = float(ref_force[2])
        r[self.rp] -= self.fraction * F
        energy -= self.fraction * F * float(state.u_ref[2])
        reaction = np.zeros(6)
        reaction[2] = r[self.rp] / self.fraction  # N: the axial force's imbalance (held: F_held - F)
        g = r_full[: 3 * len(self.nodes)].reshape(-1, 3)[self.back]
        y = (self.nodes[self.partner] + state.u[self.partner]) @ self.Q.T
        reaction[5] = float((g[:, 1] * y[:, 0] - g[:, 0] * y[:, 1]).sum())  # N·mm: the held torque
        data = None
        if want_tangent:
            extra = self._contact_tangent(cr, self.T) if cr is not None else None
            data = self._A @ a.tangent
            if extra is not None:
                np.add.at(data, self._positions(extra[0], extra[1]), extra[2])
            data[self._held_pos] = 0.0
            data[self._held_diag] = 1.0
        r[self.held] = 0.0
        return Assembled(r, data, energy, reaction, gap, a.force_scale)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        return csr_view(self.n_dofs, data, self.indices, self.indptr)

    def symmetric_upper(self, data: np.ndarray) -> sp.csr_matrix:
        """The upper triangle (diagonal included) of (K + Kᵀ)/2 for a tangent's values."""
        values = self._symmetric_part(data, self.indices, self.indptr, self._upper)
        return csr_view(self.n_dofs, values, self._upper_indices, self._upper_indptr)

    def upper_matrix(self, data: np.ndarray) -> sp.csr_matrix:
        return csr_view(self.n_dofs, data[self._upper], self._upper_indices, self._upper_indptr)


def rotation_z(theta: float) -> np.ndarray:
    """R_z(θ), the rotation by θ (rad) about the coil axis."""
    return _rz(theta)[0]


def _rz(theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R_z(θ) and its first and second derivatives."""
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    dR = np.array([[-s, -c, 0.0], [c, -s, 0.0], [0.0, 0.0, 0.0]])
    ddR = np.array([[-c, s, 0.0], [-s, -c, 0.0], [0.0, 0.0, 0.0]])
    return R, dR, ddR


class RotatingPeriodicStructure(PeriodicStructure):
    """The cell with the rotation about the axis free: a second global unknown φ (rad per
    turn; per segment f φ) whose conjugate is the axial torque (zero: the torque-free cell, or
    the straight segment's free twist), stored as state.psi[2]:

        x_back = R_z(f φ) Q x_front + (rise + f δ) e_z,   x = X + u.

    The constraint is non-linear in φ: the reduced residual is Jᵀ r with J = ∂u/∂q at the
    state, and the tangent Jᵀ K J plus the constraint's geometric stiffness Σ_b r_b · ∂²u_b/∂q²
    (its φφ and φ–u_front terms), mapped onto the pattern of the structure of J."""

    n_globals = 2

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.fixed_ref = self.fixed_ref.copy()
        self.fixed_ref[5] = False
        p = self._red[self.partner]
        self._front_dofs = 3 * p[:, None] + np.arange(3)  # (n_back, 3) reduced DOFs of the partners

    def _extra_columns(self, rows, cols, vals):
        # the φ column's structure (values set per state): the back nodes' x and y rows
        for a in range(2):
            rows.append(3 * self.back + a)
            cols.append(np.full(len(self.back), self.rp + 1))
            vals.append(np.ones(len(self.back)))
        return rows, cols, vals

    def _pattern(self) -> None:
        super()._pattern()
        # the φ–front coupling of the geometric stiffness: already in Jᵀ K J's structure (a back
        # node's φ row couples to everything its element couples to, its partner included)

    def _jacobian(self, state: State) -> sp.csr_matrix:
        """J = ∂u_full/∂q at the state (the structure of T, with the rotation's values)."""
        f = self.fraction
        R, dR, _ = _rz(f * state.psi[2])
        RQ = R @ self.Q
        y = (self.nodes[self.partner] + state.u[self.partner]) @ self.Q.T  # Q x_front
        dphi = f * (y @ dR.T)  # ∂u_back/∂φ
        T = self.T.copy()
        T.data = T.data.copy()
        rows = np.repeat(np.arange(T.shape[0]), np.diff(T.indptr))
        node, comp = rows // 3, rows % 3
        is_back = np.zeros(self.full.n_dofs // 3 + 2, dtype=bool)
        is_back[self.back] = True
        back_index = -np.ones(len(is_back), dtype=np.int64)
        back_index[self.back] = np.arange(len(self.back))
        sel = is_back[node] & (rows < 3 * len(self.nodes))
        k = back_index[node[sel]]
        col = T.indices[sel]
        a = comp[sel]
        vals = np.empty(len(k))
        phi_col = col == self.rp + 1
        d_col = col == self.rp
        nod = ~(phi_col | d_col)
        vals[phi_col] = dphi[k[phi_col], a[phi_col]]
        vals[d_col] = f
        b = (col[nod] - 3 * self._red[self.partner][k[nod]])
        vals[nod] = RQ[a[nod], b]
        T.data[np.flatnonzero(sel)] = vals
        return T

    def apply_reference(self, state: State) -> None:
        R, _, _ = _rz(self.fraction * state.psi[2])
        x_front = self.nodes[self.partner] + state.u[self.partner]
        x_back = x_front @ (R @ self.Q).T + np.array([0.0, 0.0, self.rise + self.fraction * state.u_ref[2]])
        state.u[self.back] = x_back - self.nodes[self.back]

    def globals_of(self, state: State) -> tuple[float, float]:
        return float(state.u_ref[2]), float(state.psi[2])

    def update(self, state: State, du: np.ndarray, step: float = 1.0) -> State:
        new = state.copy()
        d = step * du
        new.u[self.free_nodes] += d[: self.rp].reshape(-1, 3)
        new.u_ref[2] += d[self.rp]
        new.psi[2] += d[self.rp + 1]
        self.apply_reference(new)
        return new

    def assemble(self, state: State, C, Eth, ref_force: np.ndarray, want_tangent: bool = True) -> Assembled:
        f = self.fraction
        a = self.full.assemble(state, C, Eth, np.zeros(3), want_tangent)
        cr = self._contact(state, want_tangent)
        r_full, energy, gap = self._with_contact(a, cr)
        J = self._jacobian(state)
        r = J.T @ r_full
        self._contact_globals(r, cr)
        F = float(ref_force[2])
        r[self.rp] -= f * F
        energy -= f * F * float(state.u_ref[2])
        reaction = np.zeros(6)
        reaction[2] = r[self.rp] / f
        reaction[5] = r[self.rp + 1] / f  # N·mm: the axial torque's imbalance
        data = None
        if want_tangent:
            extra = self._contact_tangent(cr, J) if cr is not None else None
            K = self.full.matrix(a.tangent)
            P = (J.T @ K @ J).tocoo()
            # the constraint's geometric stiffness
            R, dR, ddR = _rz(f * state.psi[2])
            y = (self.nodes[self.partner] + state.u[self.partner]) @ self.Q.T
            g = r_full[: 3 * len(self.nodes)].reshape(-1, 3)[self.back]  # back nodes' forces
            G_pp = f * f * float(np.einsum("bi,bi->", g, y @ ddR.T))
            G_pf = f * (g @ dR) @ self.Q  # (n_back, 3): ∂/∂u_front of g · ∂u_b/∂φ
            rows = np.concatenate([P.row, [self.rp + 1], np.full(G_pf.size, self.rp + 1), self._front_dofs.ravel()])
            cols = np.concatenate([P.col, [self.rp + 1], self._front_dofs.ravel(), np.full(G_pf.size, self.rp + 1)])
            vals = np.concatenate([P.data, [G_pp], G_pf.ravel(), G_pf.ravel()])
            if extra is not None:
                rows, cols, vals = (np.concatenate([rows, extra[0]]), np.concatenate([cols, extra[1]]),
                                    np.concatenate([vals, extra[2]]))
            data = np.bincount(self._positions(rows, cols), weights=vals, minlength=len(self._keys))
            data[self._held_pos] = 0.0
            data[self._held_diag] = 1.0
        r[self.held] = 0.0
        return Assembled(r, data, energy, reaction, gap, a.force_scale)
