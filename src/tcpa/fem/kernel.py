"""Compiled kernels: total-Lagrangian St Venant–Kirchhoff element forces and tangents, and the
scatter of element arrays into the reduced (constrained) sparse system.

Law at each quadrature point (docs/model.md, "Material law"): F = I + ∂u/∂X, E = (FᵀF - I)/2,
S = C : (E - E_th) with C (MPa) and E_th already rotated to the global frame (Voigt order
11, 22, 33, 23, 13, 12, engineering shears). Internal force f_a = ∫ B_aᵀ S dV (N);
tangent K_ab = ∫ (B_aᵀ C B_b + (∇N_a · S ∇N_b) I) dV (N/mm). The material part of an element's
tangent is one BLAS product Bsᵀ CBs of the B and w C B rows of all its points stacked (2.7×
faster at one thread than upper-triangle loops, docs/verification.md); the geometric part is
summed per node pair over the points and added once.

With gradient_split (CalculiX 2.20's thermal kinematics, for like-for-like comparisons only) the
thermal strain tensor ε (Eth holds it, engineering shears) is subtracted from the displacement
gradient instead: E_e = ((F - ε)ᵀ(F - ε) - I)/2, S = C : E_e, still f_a = ∫ B_a(F)ᵀ S dV. That law
is neither objective nor derived from a potential: the kernel returns its exact, unsymmetric
tangent B(F)ᵀ C B(F - ε) + (∇N_a · S ∇N_b) I and a NaN energy (the line search falls back to the
residual norm). Its symmetric part alone, as the tangent, made Newton converge linearly and stall
on a five-turn coil near 103 °C; Newton factorises that part but solves with this tangent by GMRES
on its factors (tcpa.solve.newton), and factorises this tangent itself where GMRES fails.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["element_forces", "scatter", "dof_pattern", "free_pair_positions", "pattern_holds",
           "pattern_parts", "position_map", "symmetric_values", "transposed_positions"]


@njit(cache=True)
def _fill_b(B, F, dN):
    """B (6, 3·nen): the variation of the Green strain E(F) per nodal displacement (Voigt,
    engineering shears), for shape-function gradients dN (nen, 3)."""
    for a in range(dN.shape[0]):
        d0, d1, d2 = dN[a, 0], dN[a, 1], dN[a, 2]
        for k in range(3):
            col = 3 * a + k
            B[0, col] = F[k, 0] * d0
            B[1, col] = F[k, 1] * d1
            B[2, col] = F[k, 2] * d2
            B[3, col] = F[k, 1] * d2 + F[k, 2] * d1
            B[4, col] = F[k, 0] * d2 + F[k, 2] * d0
            B[5, col] = F[k, 0] * d1 + F[k, 1] * d0


@njit(parallel=True, cache=True)
def element_forces(u, conn, dN, wdet, C, Eth, want_tangent, fe, Ke, gradient_split=False):
    """Element internal forces fe (ne, 3·nen) and, if want_tangent, tangents Ke (ne, 3·nen, 3·nen).

    Args:
        u: (n_nodes, 3) mm, nodal displacements.
        conn: (ne, nen) element nodes.
        dN: (ne, nq, nen, 3) 1/mm, shape-function gradients in the reference configuration.
        wdet: (ne, nq) mm³, quadrature weight × det J.
        C: (ne, nq, 6, 6) MPa, global-frame stiffness. Eth: (ne, nq, 6) thermal Green strain
        (with gradient_split: the linear thermal strain ε).
    Returns:
        Strain energy (N·mm) of the elements (NaN with gradient_split).
    """
    ne, nen = conn.shape
    nq = dN.shape[1]
    nd = 3 * nen
    energy = np.zeros(ne)
    for e in prange(ne):
        ue = np.empty((nen, 3))
        for a in range(nen):
            for k in range(3):
                ue[a, k] = u[conn[e, a], k]
        fl = np.zeros(nd)
        B = np.empty((6, nd))
        Bt = np.empty((6, nd))
        # B and w C B(t) of every point, stacked: the material tangent is one product Bsᵀ CBs
        nt = nq if want_tangent else 0
        Bs = np.empty((6 * nt, nd))
        CBs = np.empty((6 * nt, nd))
        # geometric stiffness per node pair, summed over the points
        Kg = np.zeros((nen, nen)) if want_tangent else np.zeros((1, 1))
        H = np.empty((3, 3))
        F = np.empty((3, 3))
        Fe = np.empty((3, 3))
        Ep = np.empty((3, 3))
        S = np.empty(6)
        dE = np.empty(6)
        en = 0.0
        for q in range(nq):
            w = wdet[e, q]
            G = dN[e, q]
            for i in range(3):
                for j in range(3):
                    acc = 0.0
                    for a in range(nen):
                        acc += ue[a, i] * G[a, j]
                    H[i, j] = acc
            for i in range(3):
                for j in range(3):
                    F[i, j] = H[i, j] + (1.0 if i == j else 0.0)
            th = Eth[e, q]
            if gradient_split:
                # Fe = I + (H - ε), ε the tensor of the thermal strain (engineering shears
                # halved); E_e = (Feᵀ Fe - I)/2, formed in place (no arrays per point)
                Ep[0, 0], Ep[1, 1], Ep[2, 2] = th[0], th[1], th[2]
                Ep[1, 2] = Ep[2, 1] = 0.5 * th[3]
                Ep[0, 2] = Ep[2, 0] = 0.5 * th[4]
                Ep[0, 1] = Ep[1, 0] = 0.5 * th[5]
                for i in range(3):
                    for j in range(3):
                        Fe[i, j] = (H[i, j] - Ep[i, j]) + (1.0 if i == j else 0.0)
                for m in range(3):
                    dE[m] = 0.5 * (Fe[0, m] * Fe[0, m] + Fe[1, m] * Fe[1, m] + Fe[2, m] * Fe[2, m] - 1.0)
                dE[3] = Fe[0, 1] * Fe[0, 2] + Fe[1, 1] * Fe[1, 2] + Fe[2, 1] * Fe[2, 2]
                dE[4] = Fe[0, 0] * Fe[0, 2] + Fe[1, 0] * Fe[1, 2] + Fe[2, 0] * Fe[2, 2]
                dE[5] = Fe[0, 0] * Fe[0, 1] + Fe[1, 0] * Fe[1, 1] + Fe[2, 0] * Fe[2, 1]
            else:
                for m in range(3):
                    dE[m] = 0.5 * (F[0, m] * F[0, m] + F[1, m] * F[1, m] + F[2, m] * F[2, m] - 1.0) - th[m]
                dE[3] = F[0, 1] * F[0, 2] + F[1, 1] * F[1, 2] + F[2, 1] * F[2, 2] - th[3]
                dE[4] = F[0, 0] * F[0, 2] + F[1, 0] * F[1, 2] + F[2, 0] * F[2, 2] - th[4]
                dE[5] = F[0, 0] * F[0, 1] + F[1, 0] * F[1, 1] + F[2, 0] * F[2, 1] - th[5]
            Cq = C[e, q]
            for m in range(6):
                acc = 0.0
                for n in range(6):
                    acc += Cq[m, n] * dE[n]
                S[m] = acc
            for m in range(6):
                en += 0.5 * w * dE[m] * S[m]
            _fill_b(B, F, G)
            for i in range(nd):
                acc = 0.0
                for m in range(6):
                    acc += B[m, i] * S[m]
                fl[i] += w * acc
            if want_tangent:
                if gradient_split:
                    _fill_b(Bt, Fe, G)
                Bc = Bt if gradient_split else B  # the B that C multiplies
                B0, B1, B2, B3, B4, B5 = Bc[0], Bc[1], Bc[2], Bc[3], Bc[4], Bc[5]
                for m in range(6):  # this point's rows: B, and w C B(t) in one pass along the DOFs
                    c0, c1, c2 = w * Cq[m, 0], w * Cq[m, 1], w * Cq[m, 2]
                    c3, c4, c5 = w * Cq[m, 3], w * Cq[m, 4], w * Cq[m, 5]
                    Bm, CBm = Bs[6 * q + m], CBs[6 * q + m]
                    for j in range(nd):
                        Bm[j] = B[m, j]
                        CBm[j] = (c0 * B0[j] + c1 * B1[j] + c2 * B2[j] + c3 * B3[j] + c4 * B4[j]
                                  + c5 * B5[j])
                for a in range(nen):  # geometric stiffness (∇N_a · S ∇N_b) I, upper (b >= a)
                    g0 = w * (G[a, 0] * S[0] + G[a, 1] * S[5] + G[a, 2] * S[4])
                    g1 = w * (G[a, 0] * S[5] + G[a, 1] * S[1] + G[a, 2] * S[3])
                    g2 = w * (G[a, 0] * S[4] + G[a, 1] * S[3] + G[a, 2] * S[2])
                    Kga = Kg[a]
                    for b in range(a, nen):
                        Kga[b] += g0 * G[b, 0] + g1 * G[b, 1] + g2 * G[b, 2]
        if want_tangent:
            # material part Σ_q B_qᵀ (w C B_q) (B(F)ᵀ (w C B(F - ε)) with gradient_split: not
            # symmetric) as one matrix product (BLAS); then the geometric part, symmetric
            np.dot(Bs.T, CBs, Ke[e])
            for a in range(nen):
                for b in range(a, nen):
                    g = Kg[a, b]
                    for k in range(3):
                        Ke[e, 3 * a + k, 3 * b + k] += g
                        if b > a:
                            Ke[e, 3 * b + k, 3 * a + k] += g
        for i in range(nd):
            fe[e, i] = fl[i]
        energy[e] = en
    if gradient_split:
        return np.nan
    return energy.sum()


@njit(cache=True)
def _find(indices, lo, hi, col):
    while lo < hi:
        mid = (lo + hi) // 2
        if indices[mid] < col:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def dof_pattern(node_indptr, node_indices):
    """The CSR pattern (indptr, indices, int64, sorted rows) of three DOFs per node from a
    node pattern (sorted rows): node a's DOF 3a + k couples DOF 3b + l wherever a couples b (the
    Kronecker product with a 3×3 block of ones)."""
    nn = len(node_indptr) - 1
    indptr = np.empty(3 * nn + 1, dtype=np.int64)
    indptr[0] = 0
    for a in range(nn):
        deg = node_indptr[a + 1] - node_indptr[a]
        for k in range(3):
            indptr[3 * a + k + 1] = indptr[3 * a + k] + 3 * deg
    indices = np.empty(indptr[3 * nn], dtype=np.int64)
    for a in range(nn):
        for k in range(3):
            q = indptr[3 * a + k]
            for p in range(node_indptr[a], node_indptr[a + 1]):
                b = node_indices[p]
                for m in range(3):
                    indices[q + m] = 3 * b + m
                q += 3
    return indptr, indices


@njit(cache=True)
def pattern_parts(indptr, indices, is_held):
    """Of a CSR pattern (sorted rows): the positions of its upper triangle (column >= row) with
    that triangle's own indptr and indices, and the positions in the rows or columns of the
    DOFs is_held marks, and of their diagonal entries."""
    n = len(indptr) - 1
    upper_indptr = np.zeros(n + 1, dtype=np.int64)
    n_held = 0
    n_diag = 0
    for i in range(n):
        c = 0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            c += j >= i
            if is_held[i] or is_held[j]:
                n_held += 1
                n_diag += is_held[i] and j == i
        upper_indptr[i + 1] = upper_indptr[i] + c
    upper = np.empty(upper_indptr[n], dtype=np.int64)
    upper_indices = np.empty(upper_indptr[n], dtype=np.int64)
    held_pos = np.empty(n_held, dtype=np.int64)
    held_diag = np.empty(n_diag, dtype=np.int64)
    q = h = d = 0
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j >= i:
                upper[q] = p
                upper_indices[q] = j
                q += 1
            if is_held[i] or is_held[j]:
                held_pos[h] = p
                h += 1
                if is_held[i] and j == i:
                    held_diag[d] = p
                    d += 1
    return upper, upper_indptr, upper_indices, held_pos, held_diag


@njit(cache=True)
def pattern_holds(conn, rigid, dof_map, rp, indptr, indices):
    """Whether a CSR pattern holds every entry the elements conn (ne, nen) couple: each (free,
    free) pair of an element's DOFs, and where rigid[e] (the element has a rigid-end node) each
    of its free DOFs with the reference point's six, rp to rp + 5 (the pattern is symmetric)."""
    ne, nen = conn.shape
    nd = 3 * nen
    for e in range(ne):
        for i in range(nd):
            gi = dof_map[3 * conn[e, i // 3] + i % 3]
            if gi < 0:
                continue
            hi = indptr[gi + 1]
            for j in range(nd + (6 if rigid[e] else 0)):
                gj = rp + j - nd if j >= nd else dof_map[3 * conn[e, j // 3] + j % 3]
                if gj >= 0:
                    p = _find(indices, indptr[gi], hi, gj)
                    if p == hi or indices[p] != gj:
                        return False
    return True


@njit(cache=True)
def position_map(old_indptr, old_indices, new_indptr, new_indices):
    """(nnz_old + 1,) int32: the position in a CSR pattern of each entry of a pattern it holds
    (both with sorted rows), then -1, so that a position array indexed through it keeps its -1
    entries."""
    out = np.empty(len(old_indices) + 1, dtype=np.int32)
    out[len(old_indices)] = -1
    for i in range(len(old_indptr) - 1):
        q = new_indptr[i]
        for p in range(old_indptr[i], old_indptr[i + 1]):
            c = old_indices[p]
            while new_indices[q] != c:
                q += 1
            out[p] = q
    return out


@njit(cache=True)
def free_pair_positions(conn, dof_map, indptr, indices):
    """CSR position of every (free, free) entry of each element matrix; -1 for other pairs."""
    ne, nen = conn.shape
    nd = 3 * nen
    pos = -np.ones((ne, nd, nd), dtype=np.int32)
    for e in range(ne):
        for i in range(nd):
            gi = dof_map[3 * conn[e, i // 3] + i % 3]
            if gi < 0:
                continue
            for j in range(nd):
                gj = dof_map[3 * conn[e, j // 3] + j % 3]
                if gj >= 0:
                    pos[e, i, j] = _find(indices, indptr[gi], indptr[gi + 1], gj)
    return pos


@njit(cache=True)
def scatter(conn, fe, Ke, want_tangent, dof_map, pos, T, rp, indptr, rp_row_pos, data, r, r_slave):
    """Add element arrays into the reduced system.

    dof_map[3·node + k]: >= 0 reduced free DOF; -1 clamped; <= -2: slave DOF s = -2 - value of the
    rigid end, whose variation is δu_s = T[s] · (δu_ref, δω) (T: (n_slave_dofs, 6)). The 6 reference
    point DOFs are rp..rp+5, the last columns of every row that couples to them. r_slave collects
    the slaves' nodal forces (for the constraint's geometric stiffness).
    """
    ne, nen = conn.shape
    nd = 3 * nen
    gl = np.empty(nd, dtype=np.int64)
    for e in range(ne):
        for i in range(nd):
            gl[i] = dof_map[3 * conn[e, i // 3] + i % 3]
        for i in range(nd):
            gi = gl[i]
            v = fe[e, i]
            if gi >= 0:
                r[gi] += v
            elif gi <= -2:
                s = -2 - gi
                r_slave[s] += v
                for k in range(6):
                    r[rp + k] += T[s, k] * v
        if not want_tangent:
            continue
        for i in range(nd):
            gi = gl[i]
            if gi == -1:
                continue
            for j in range(nd):
                gj = gl[j]
                if gj == -1:
                    continue
                v = Ke[e, i, j]
                if gi >= 0 and gj >= 0:
                    data[pos[e, i, j]] += v
                elif gi >= 0:
                    sj = -2 - gj
                    base = indptr[gi + 1] - 6
                    for k in range(6):
                        data[base + k] += v * T[sj, k]
                elif gj >= 0:
                    si = -2 - gi
                    for k in range(6):
                        data[rp_row_pos[k, gj]] += T[si, k] * v
                else:
                    si, sj = -2 - gi, -2 - gj
                    for k in range(6):
                        tk = T[si, k] * v
                        if tk == 0.0:
                            continue
                        base = indptr[rp + k + 1] - 6
                        for m in range(6):
                            data[base + m] += tk * T[sj, m]


@njit(cache=True)
def transposed_positions(indices, indptr):
    """(t, ok): t[p] the position of entry (j, i) for each entry p = (i, j) of a CSR pattern with
    sorted rows; ok whether the pattern is structurally symmetric. One pass over the rows in
    order: the k-th row to hold column j is, by symmetry and sorted rows, row j's k-th column."""
    n = len(indptr) - 1
    nxt = indptr[:-1].copy()
    t = np.empty(len(indices), dtype=np.int64)
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            q = nxt[j]
            if q >= indptr[j + 1] or indices[q] != i:
                return t, False
            t[p] = q
            nxt[j] = q + 1
    for j in range(n):  # every entry of every row was some entry's transpose
        if nxt[j] != indptr[j + 1]:
            return t, False
    return t, True


@njit(parallel=True, cache=True)
def symmetric_values(data, at, transposed):
    """(data[at] + data[transposed]) / 2, entry by entry: the symmetric part's values at the
    positions `at` of a tangent's values, `transposed` the positions of their transposes."""
    out = np.empty(len(at))
    for i in prange(len(at)):
        out[i] = 0.5 * (data[at[i]] + data[transposed[i]])
    return out
