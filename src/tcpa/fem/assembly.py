"""Assembly of the constrained nonlinear system: quadrature data, the reduced sparse pattern
(built once), clamped nodes, and a rigid end tied to a reference point with finite rotations.

Reduced unknowns: the free nodal displacements, then the reference point's translation u_ref
(mm) and total rotation vector ψ (rad, R = exp(ψ̂), Abaqus' UR). A rigid-end node i moves as
x_i = X_c + u_ref + R a⁰_i with a⁰_i = X_i - X_c; its variation is
δx_i = δu_ref + (J(ψ) δψ) × a_i, a_i = R a⁰_i, J the left Jacobian of the exponential map. A held
component of ψ (e.g. the rotation about the coil axis) is then exactly zero.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from .elements import element_type, quadrature
from .kernel import (dof_pattern, element_forces, free_pair_positions, pattern_holds, pattern_parts,
                     position_map, scatter, symmetric_values, transposed_positions)

__all__ = ["Assembled", "QuadratureBlock", "quadrature_block", "Structure", "State", "csr_view",
           "rotation_matrix", "rotation_vector"]


@dataclass
class QuadratureBlock:
    """Reference-configuration quadrature data of one element block."""

    kind: str
    conn: np.ndarray  #: (ne, nen)
    dN: np.ndarray  #: (ne, nq, nen, 3) 1/mm
    wdet: np.ndarray  #: (ne, nq) mm³
    X: np.ndarray  #: (ne, nq, 3) mm, quadrature points
    param: np.ndarray  #: (ne, nq) centerline parameter interpolated from the nodes
    N: np.ndarray  #: (nq, nen)

    @property
    def shape(self) -> tuple[int, int]:
        return self.wdet.shape


def quadrature_block(kind: str, conn: np.ndarray, nodes: np.ndarray, node_param: np.ndarray,
                     integration: str) -> QuadratureBlock:
    et = element_type(kind)
    pts, w = quadrature(kind, integration)
    N, dNr = et.shape(pts)
    Xe = nodes[conn]  # (ne, nen, 3)
    J = np.einsum("eai,qaj->eqij", Xe, dNr)  # dX_i/dξ_j
    det = np.linalg.det(J)
    if det.min() <= 0:
        bad = int(np.argmin(det.min(axis=1)))
        raise ValueError(f"mesh: element {bad} of {kind} has a non-positive Jacobian "
                         f"({det.min():.3g}); the mesh is inverted or too distorted")
    Jinv = np.linalg.inv(J)
    dN = np.einsum("qaj,eqji->eqai", dNr, Jinv)
    X = np.einsum("qa,eai->eqi", N, Xe)
    param = np.einsum("qa,ea->eq", N, node_param[conn])
    return QuadratureBlock(kind, conn, np.ascontiguousarray(dN), det * w[None, :], X, param, N)


def _hat(a: np.ndarray) -> np.ndarray:
    z = np.zeros(a.shape[:-1])
    return np.stack([np.stack([z, -a[..., 2], a[..., 1]], -1),
                     np.stack([a[..., 2], z, -a[..., 0]], -1),
                     np.stack([-a[..., 1], a[..., 0], z], -1)], -2)


def rotation_matrix(w: np.ndarray) -> np.ndarray:
    """exp(ŵ) by Rodrigues' formula (w: rotation vector, rad)."""
    th = float(np.linalg.norm(w))
    W = _hat(np.asarray(w, dtype=float))
    if th < 1e-12:
        return np.eye(3) + W + 0.5 * W @ W
    return np.eye(3) + np.sin(th) / th * W + (1 - np.cos(th)) / th**2 * W @ W


def left_jacobian(psi: np.ndarray) -> np.ndarray:
    """J(ψ) with d exp(ψ̂) = (J dψ)^ exp(ψ̂): I + (1 - cos θ)/θ² ψ̂ + (θ - sin θ)/θ³ ψ̂²."""
    th = float(np.linalg.norm(psi))
    W = _hat(np.asarray(psi, dtype=float))
    if th < 1e-6:
        return np.eye(3) + 0.5 * W + W @ W / 6.0
    return np.eye(3) + (1 - np.cos(th)) / th**2 * W + (th - np.sin(th)) / th**3 * W @ W


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector (rad) of a rotation matrix (log map)."""
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    th = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-8:
        return 0.5 * v
    return th / (2 * np.sin(th)) * v


@dataclass
class State:
    """Configuration of the structure: nodal displacements and the reference point."""

    u: np.ndarray  #: (n_nodes, 3) mm
    u_ref: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: mm
    psi: np.ndarray = field(default_factory=lambda: np.zeros(3))  #: rad, rotation vector of the end
    history: Any = None  #: the contact's friction anchors at the last converged state
    #: (tcpa.fem.contact.Anchors; None: frictionless, or nothing in contact yet); never changed in place

    @property
    def R(self) -> np.ndarray:
        return rotation_matrix(self.psi)

    def copy(self) -> "State":
        return State(self.u.copy(), self.u_ref.copy(), self.psi.copy(), self.history)


@dataclass(frozen=True)
class Assembled:
    """What one assembly of the reduced system gives back."""

    residual: np.ndarray  #: (n_dofs,) N and N·mm, f_int - f_ext with the held DOFs' rows zeroed
    tangent: np.ndarray | None  #: nonzeros of the reduced tangent, aligned with Structure.indices
    energy: float  #: N·mm, strain + contact energy minus the load's work
    reaction: np.ndarray  #: (6,) N, N·mm: the reference point's residual before the held rows are
    #: zeroed, i.e. at held DOFs the support's force / moment
    gap: float  #: mm, smallest contact gap of the state (+inf without contact or none near)
    force_scale: float = 0.0  #: N, the rms of the elements' nodal forces: the problem's force level
    active: Any = None  #: the slave points whose contact carries force (sorted), or None without contact


class Structure:
    """The discretised solid with its constraints, assembling residual and tangent in the reduced
    unknowns. The sparse pattern, the scatter positions and the PARDISO upper-triangle view are
    built once here."""

    def __init__(self, nodes: np.ndarray, blocks: list[QuadratureBlock], clamped: np.ndarray,
                 rigid: np.ndarray, reference_point: np.ndarray, fixed_ref_dofs: np.ndarray,
                 gradient_split: bool = False, contact=None, held: np.ndarray | None = None):
        """
        Args:
            nodes: (n_nodes, 3) reference coordinates (mm).
            clamped: node indices with u = 0.
            rigid: node indices tied to the reference point.
            reference_point: (3,) X_c, mm.
            fixed_ref_dofs: (6,) bool, reference-point DOFs held at zero increment
                (u_x, u_y, u_z, ω_x, ω_y, ω_z).
            gradient_split: CalculiX 2.20's thermal kinematics (see tcpa.fem.kernel).
            contact: a tcpa.fem.contact.Contact, or None. Its pairs join the sparse pattern as
                they come near (the pattern only grows; PARDISO re-analyses it then).
            held: global DOF indices (3·node + k) of free nodes held at zero (e.g. u_z for plane
                strain); they stay in the system as identity rows.
        """
        self.nodes = nodes
        self.gradient_split = gradient_split
        #: whether the tangent is symmetric (not with CalculiX's thermal kinematics or friction)
        self.symmetric = not gradient_split and (contact is None or contact.friction == 0.0)
        self.blocks = blocks
        n = len(nodes)
        self.n_nodes = n
        self.reference_point = np.asarray(reference_point, dtype=float)
        self.rigid = np.asarray(rigid)
        self.a0 = nodes[self.rigid] - self.reference_point
        self.fixed_ref = np.asarray(fixed_ref_dofs, dtype=bool)
        status = np.zeros(n, dtype=np.int64)  # 0 free, 1 clamped, 2 rigid
        status[clamped] = 1
        status[self.rigid] = 2
        free_nodes = np.flatnonzero(status == 0)
        self.free_nodes = free_nodes
        nf = 3 * len(free_nodes)
        self.rp = nf
        self.n_dofs = nf + 6
        dof_map = -np.ones(3 * n, dtype=np.int64)
        dof_map[(3 * free_nodes[:, None] + np.arange(3)).ravel()] = np.arange(nf)
        slave_pos = np.empty(n, dtype=np.int64)
        slave_pos[self.rigid] = np.arange(len(self.rigid))
        sl = (3 * self.rigid[:, None] + np.arange(3)).ravel()
        dof_map[sl] = -2 - (3 * slave_pos[self.rigid][:, None] + np.arange(3)).ravel()
        self.dof_map = dof_map
        self.contact = contact
        self._symmetric_part = SymmetricPart()
        self._status = status
        nfn = 0 if contact is None else contact.surface.faces.shape[1]
        self._contact_keys = np.zeros(0, dtype=np.int64)  # sf · n_faces + mf, sorted
        self._contact_grown = False  # whether those pairs couple nodes the mesh does not
        self._contact_conn = np.zeros((0, 2 * nfn), dtype=np.int64)
        self._contact_pos = np.zeros((0, 6 * nfn, 6 * nfn), dtype=np.int32)
        held = np.zeros(0, dtype=np.int64) if held is None else np.asarray(held, dtype=np.int64)
        red = dof_map[held]
        if (red <= -2).any():
            raise ValueError("held DOFs must not belong to the rigid end")
        self._held = red[red >= 0]
        self._contact_assembly_seconds = 0.0
        self._build_pattern(status, free_nodes)
        self.pos = [free_pair_positions(b.conn, dof_map, self.indptr, self.indices) for b in blocks]
        self._fe = [np.empty((b.conn.shape[0], 3 * b.conn.shape[1])) for b in blocks]
        self._Ke = [np.empty((b.conn.shape[0], 3 * b.conn.shape[1], 3 * b.conn.shape[1]))
                    for b in blocks]

    # --------------------------------------------------------------------- pattern (once)
    def _build_pattern(self, status: np.ndarray, free_nodes: np.ndarray) -> None:
        n = self.n_nodes
        nfn = len(free_nodes)
        node_red = -np.ones(n, dtype=np.int64)
        node_red[free_nodes] = np.arange(nfn)
        node_red[self.rigid] = nfn  # the reference point: pseudo-nodes nfn (u_ref), nfn+1 (ω)
        rows, cols = [], []
        conns = [b.conn for b in self.blocks]
        if len(self._contact_conn):
            conns.append(self._contact_conn)
        for conn in conns:
            m = node_red[conn]  # (ne, nen)
            has_rigid = (status[conn] == 2).any(axis=1)
            ext = np.hstack([m, np.where(has_rigid, nfn + 1, -1)[:, None]])
            r = np.repeat(ext, ext.shape[1], axis=1).ravel()
            c = np.tile(ext, (1, ext.shape[1])).ravel()
            keep = (r >= 0) & (c >= 0)
            rows.append(r[keep])
            cols.append(c[keep])
        rows.append(np.array([nfn, nfn, nfn + 1, nfn + 1]))
        cols.append(np.array([nfn, nfn + 1, nfn, nfn + 1]))
        r, c = np.concatenate(rows), np.concatenate(cols)
        nn = nfn + 2
        A = sp.csr_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(nn, nn))
        A.sum_duplicates()  # sorted rows
        self.indptr, self.indices = dof_pattern(A.indptr.astype(np.int64), A.indices.astype(np.int64))
        nnz = len(self.indices)
        rp = self.rp
        self.rp_row_pos = -np.ones((6, self.n_dofs), dtype=np.int64)
        for k in range(6):
            lo, hi = self.indptr[rp + k], self.indptr[rp + k + 1]
            self.rp_row_pos[k, self.indices[lo:hi]] = np.arange(lo, hi)
        is_held = np.zeros(self.n_dofs, dtype=bool)
        is_held[self._held] = True
        self.upper, self.upper_indptr, self.upper_indices, self.held_pos, self.held_diag = \
            pattern_parts(self.indptr, self.indices, is_held)
        self.diag_pos = self.rp_row_pos[np.arange(6), rp + np.arange(6)]
        # positions of the fixed reference DOFs' rows and columns
        fixed_pos = []
        for k in np.flatnonzero(self.fixed_ref):
            lo, hi = self.indptr[rp + k], self.indptr[rp + k + 1]
            fixed_pos.append(np.arange(lo, hi))
            cols_k = self.indices[lo:hi]
            fixed_pos.append(self.indptr[cols_k + 1] - 6 + k)
        self.fixed_pos = np.concatenate(fixed_pos) if fixed_pos else np.zeros(0, dtype=np.int64)
        self.nnz = nnz

    @property
    def contact_seconds(self) -> float:
        """s, wall time this structure's contact has taken so far: its evaluations (searches,
        projections, pair forces, for whatever caller) and the assembly of their forces and
        tangents, the sparse pattern's growth included; 0 without contact."""
        if self.contact is None:
            return 0.0
        return self.contact.seconds + self._contact_assembly_seconds

    @property
    def contact_coupled(self) -> bool:
        """Whether contact pairs have grown the sparse pattern beyond the mesh's own couplings
        (pairs whose nodes the mesh couples already leave it as built, and so does this). It
        depends on the set of pairs alone, not on the order they came in, so a resumed run,
        which restores them at once, finds the same answer as the uninterrupted one."""
        return self._contact_grown

    @property
    def pattern_keys(self) -> np.ndarray:
        """The (slave face, master face) pairs the sparse pattern couples, as sorted keys
        slave · n_faces + master: what the pattern grew by since the model was built."""
        return self._contact_keys.copy()

    def restore_pattern(self, keys: np.ndarray) -> None:
        """Grow the pattern by the pairs of pattern_keys (a resumed run's pattern, and so its
        factorisations, are then the uninterrupted run's)."""
        keys = np.asarray(keys, dtype=np.int64)
        if self.contact is not None and len(keys):
            nf = len(self.contact.surface.faces)
            self._ensure_contact_pattern(np.stack([keys // nf, keys % nf], axis=1))

    def _ensure_contact_pattern(self, pairs: np.ndarray) -> None:
        """Grow the pattern so that it couples every (slave face, master face) pair given."""
        F = self.contact.surface.faces
        nf = len(F)
        keys = pairs[:, 0] * nf + pairs[:, 1]
        new = np.setdiff1d(keys, self._contact_keys)
        if len(new) == 0:
            return
        self._contact_keys = np.union1d(self._contact_keys, new)
        self._contact_conn = np.hstack([self.contact.slave_faces[self._contact_keys // nf],
                                        F[self._contact_keys % nf]])
        conn = np.hstack([self.contact.slave_faces[new // nf], F[new % nf]])
        rigid = (self._status[conn] == 2).any(axis=1)
        if not pattern_holds(conn, rigid, self.dof_map, self.rp, self.indptr, self.indices):
            # the new pairs couple nodes the pattern does not: built anew (a superset of the
            # old one, so the blocks' scatter positions are mapped rather than searched again)
            before = (self.indptr, self.indices)
            self._build_pattern(self._status, self.free_nodes)
            self._contact_grown = True
            moved = position_map(*before, self.indptr, self.indices)
            self.pos = [moved[pos] for pos in self.pos]
        # else they couple only nodes coupled already: the same pattern, kept as the same
        # arrays, so that the linear solver keeps its analysis of it
        self._contact_pos = free_pair_positions(self._contact_conn, self.dof_map, self.indptr,
                                                self.indices)

    def contact_state(self, state: State):
        """The contact result (gaps, active pairs) of a state, or None without contact."""
        if self.contact is None:
            return None
        return self.contact.evaluate(self.nodes + state.u, False, state.history)

    def commit(self, state: State) -> State:
        """The converged state with its contact's friction anchors renewed (tcpa.fem.contact.
        Contact.commit); the state itself without friction."""
        if self.contact is None or self.contact.friction == 0.0:
            return state
        new = state.copy()
        new.history = self.contact.commit(self.nodes + state.u, state.history)
        return new

    # --------------------------------------------------------------------- kinematics
    def slave_map(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """a_i = R a⁰_i and T (3·n_rigid, 6) with δu_i = T_i · (δu_ref, δψ)."""
        a = self.a0 @ state.R.T
        ns = len(a)
        T = np.zeros((ns, 3, 6))
        T[:, :, :3] = np.eye(3)
        T[:, :, 3:] = -_hat(a) @ left_jacobian(state.psi)
        return a, T.reshape(3 * ns, 6)

    def rotation_gradient(self, psi: np.ndarray, f: np.ndarray) -> np.ndarray:
        """∂/∂ψ Σ_i f_i · (R(ψ) a⁰_i) = J(ψ)ᵀ Σ_i a_i × f_i for fixed nodal forces f (n_rigid, 3)."""
        a = self.a0 @ rotation_matrix(psi).T
        return left_jacobian(psi).T @ np.cross(a, f).sum(axis=0)

    def rotation_hessian(self, psi: np.ndarray, f: np.ndarray, h: float = 1e-5) -> np.ndarray:
        """Σ_i f_i · ∂²(R(ψ) a⁰_i)/∂ψ² (N·mm): the rigid map's geometric stiffness, by central
        differences of the analytic gradient (error O(h²) ≈ 1e-10 relative)."""
        H = np.empty((3, 3))
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            H[:, k] = (self.rotation_gradient(psi + e, f) - self.rotation_gradient(psi - e, f)) / (2 * h)
        return 0.5 * (H + H.T)

    def apply_reference(self, state: State) -> None:
        """Place the rigid-end nodes from the reference point's translation and rotation."""
        state.u[self.rigid] = state.u_ref + self.a0 @ state.R.T - self.a0

    def update(self, state: State, du: np.ndarray, step: float = 1.0) -> State:
        """A new state advanced by step × the reduced correction du."""
        new = state.copy()
        d = step * du
        new.u[self.free_nodes] += d[: self.rp].reshape(-1, 3)
        new.u_ref += d[self.rp: self.rp + 3]
        new.psi += d[self.rp + 3: self.rp + 6]
        self.apply_reference(new)
        return new

    # --------------------------------------------------------------------- assembly
    def assemble(self, state: State, C: list[np.ndarray], Eth: list[np.ndarray],
                 ref_force: np.ndarray, want_tangent: bool = True) -> Assembled:
        """Reduced residual r = f_int - f_ext (N, N·mm) and, if asked, the tangent data
        (aligned with self.indices), at the global-frame stiffness C and thermal Green strain
        Eth per block; ref_force: (3,) N, external force at the reference point."""
        a, T = self.slave_map(state)
        cr = None
        min_gap = np.inf
        if self.contact is not None:
            cr = self.contact.evaluate(self.nodes + state.u, want_tangent, state.history)
            t0 = time.perf_counter()
            finite = cr.gap[np.isfinite(cr.gap)]
            min_gap = float(finite.min()) if len(finite) else np.inf
            keys = cr.sf * len(self.contact.surface.faces) + cr.mf  # the active pairs'
            if want_tangent and len(np.setdiff1d(keys, self._contact_keys)):
                # an active pair outside the pattern: grow it to every pair near contact, so
                # that the points about to touch need no new pattern (and analysis) of their own
                self._ensure_contact_pattern(cr.near_pairs)
            self._contact_assembly_seconds += time.perf_counter() - t0
        r = np.zeros(self.n_dofs)
        r_slave = np.zeros(T.shape[0])
        data = np.zeros(self.nnz) if want_tangent else np.zeros(1)
        energy = 0.0
        squares, entries = 0.0, 0
        for b, pos, fe, Ke, Cb, Eb in zip(self.blocks, self.pos, self._fe, self._Ke, C, Eth):
            energy += element_forces(state.u, b.conn, b.dN, b.wdet, Cb, Eb, want_tangent, fe, Ke,
                                     self.gradient_split)
            squares += float(np.einsum("ij,ij->", fe, fe))
            entries += fe.size
            scatter(b.conn, fe, Ke, want_tangent, self.dof_map, pos, T, self.rp, self.indptr,
                    self.rp_row_pos, data, r, r_slave)
        if cr is not None and len(cr.sf):
            t0 = time.perf_counter()
            F = self.contact.surface.faces
            rows = np.searchsorted(self._contact_keys, keys)
            if want_tangent:
                pos, Kc = self._contact_pos[rows], cr.Ke
            else:
                pos, Kc = np.zeros((1, 1, 1), dtype=np.int32), np.zeros((1, 1, 1))
            scatter(np.hstack([self.contact.slave_faces[cr.sf], F[cr.mf]]), cr.fe, Kc, want_tangent,
                    self.dof_map, pos, T, self.rp, self.indptr, self.rp_row_pos, data, r, r_slave)
            energy += cr.energy
            self._contact_assembly_seconds += time.perf_counter() - t0
        r[self.rp: self.rp + 3] -= ref_force
        energy -= float(ref_force @ state.u_ref)
        if want_tangent:
            H = self.rotation_hessian(state.psi, r_slave.reshape(-1, 3))
            rp = self.rp
            for k in range(3):
                for m in range(3):
                    data[self.rp_row_pos[3 + k, rp + 3 + m]] += H[k, m]
            data[self.fixed_pos] = 0.0
            data[self.diag_pos[self.fixed_ref]] = 1.0
            data[self.held_pos] = 0.0
            data[self.held_diag] = 1.0
        reaction = r[self.rp: self.rp + 6].copy()  # at held DOFs: the support's force / moment
        r[self.rp + np.flatnonzero(self.fixed_ref)] = 0.0
        r[self._held] = 0.0
        return Assembled(r, data if want_tangent else None, energy, reaction, min_gap,
                         float(np.sqrt(squares / max(entries, 1))),
                         None if cr is None else np.unique(cr.point))

    def symmetric_upper(self, data: np.ndarray) -> sp.csr_matrix:
        """The upper triangle (diagonal included) of (K + Kᵀ)/2 for a tangent's values, as
        upper_matrix gives K's own."""
        values = self._symmetric_part(data, self.indices, self.indptr, self.upper)
        return csr_view(self.n_dofs, values, self.upper_indices, self.upper_indptr)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The full reduced tangent as CSR (a new matrix object sharing the pattern arrays: no
        validation or copy of the pattern); symmetric unless gradient_split."""
        return csr_view(self.n_dofs, data, self.indices, self.indptr)

    def upper_matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """Its upper triangle, diagonal included (PARDISO's symmetric input)."""
        return csr_view(self.n_dofs, data[self.upper], self.upper_indices, self.upper_indptr)


def transpose_positions(indices: np.ndarray, indptr: np.ndarray) -> np.ndarray:
    """For a structurally symmetric CSR pattern with sorted rows, the position of entry (j, i)
    for each entry (i, j): data[transpose_positions(...)] are the transpose's values."""
    t, ok = transposed_positions(np.asarray(indices, dtype=np.int64), np.asarray(indptr, dtype=np.int64))
    if not ok:
        raise ValueError("the sparse pattern is not structurally symmetric")
    return t


class SymmetricPart:
    """The values of (K + Kᵀ)/2 at given positions of a tangent's values on a structure's
    pattern (its upper triangle's), the transposes' positions (transpose_positions) taken once
    per pattern and positions (recognised by their indptr and position array objects)."""

    def __init__(self):
        self._positions, self._of = None, (None, None)

    def __call__(self, data: np.ndarray, indices: np.ndarray, indptr: np.ndarray,
                 at: np.ndarray) -> np.ndarray:
        if self._of[0] is not indptr or self._of[1] is not at:  # a new pattern or positions
            self._positions, self._of = transpose_positions(indices, indptr)[at], (indptr, at)
        return symmetric_values(data, at, self._positions)


def csr_view(n: int, data: np.ndarray, indices: np.ndarray, indptr: np.ndarray) -> sp.csr_matrix:
    """An n × n CSR matrix on given, sorted pattern arrays (shared, not copied or validated: the
    linear solver recognises a pattern it has analysed by its indptr object)."""
    m = sp.csr_matrix((n, n))
    m.data, m.indices, m.indptr = data, indices, indptr
    m.has_sorted_indices = True
    return m
