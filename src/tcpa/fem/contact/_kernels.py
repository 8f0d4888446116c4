"""The pairs' forces and tangents, numba-compiled: private to `Contact` (docs/model.md, "Contact
between turns": Tangent).

A pair's energy is w ω(ξ*) Φ(g) (w: the slave point's reference area, mm²; ω: the blending
weight, tcpa.fem.contact.law). Its force on the two faces' nodes is
∂/∂x [w ω Φ(g)] = w (ω Φ'(g) ∇g + Φ(g) ∂ω/∂ξ* ∇ξ*), with ∇g = (φ_s(ζ) n, -φ_m(ξ*) n) (exact at
the closest point, where ∂g/∂ξ = 0) and ∇ξ* from the projection's optimality condition; the
tangent is the complex-step derivative of that force through the projection (exact to
round-off), symmetrised.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .law import blend_weight, penalty_law
from .projection import _dot3, _gap_ws


@njit(cache=True)
def _pair_gradient(xs_nodes, phi, xm_nodes, kind_m, xi0, eta0, w, eps, delta, beta, open_side, N,
                   dN, ddN, out, grad):
    """One pair's energy E = w ω(ξ*) Φ(g) (N·mm) and its gradient into grad (3(ns+nm),), in the
    coordinates' scalar type. Returns (E, ξ*, η*, ω p)."""
    g, xi, eta, n0, n1, n2 = _gap_ws(xs_nodes, phi, xm_nodes, kind_m, xi0, eta0, N, dN, ddN, out)
    pr, _, Phi = penalty_law(g, eps, delta)
    ns, nm = xs_nodes.shape[0], xm_nodes.shape[0]
    if beta > 0.0:
        Sx, dSx = blend_weight(xi, beta, open_side[0], open_side[1])
        Sy, dSy = blend_weight(eta, beta, open_side[2], open_side[3])
    else:
        Sx, dSx, Sy, dSy = 1.0 + 0.0 * g, 0.0 * g, 1.0 + 0.0 * g, 0.0 * g
    om = Sx * Sy
    c = -w * om * pr  # w ω Φ'(g)
    for a in range(ns):
        grad[3 * a], grad[3 * a + 1], grad[3 * a + 2] = c * phi[a] * n0, c * phi[a] * n1, c * phi[a] * n2
    for b in range(nm):
        k = 3 * (ns + b)
        grad[k], grad[k + 1], grad[k + 2] = -c * N[b] * n0, -c * N[b] * n1, -c * N[b] * n2
    ex, ey = w * Phi * dSx * Sy, w * Phi * Sx * dSy  # w Φ ∂ω/∂ξ, w Φ ∂ω/∂η
    if ex.real != 0.0 or ey.real != 0.0:
        # ∇ξ* from F_i = (x_s - x_m(ξ*)) · x_m,i = 0: H dξ* = (∂F/∂x) dx
        d0, d1, d2 = -out[0, 0], -out[0, 1], -out[0, 2]
        for a in range(ns):
            d0 += phi[a] * xs_nodes[a, 0]
            d1 += phi[a] * xs_nodes[a, 1]
            d2 += phi[a] * xs_nodes[a, 2]
        h11 = _dot3(out, 1, out[1, 0], out[1, 1], out[1, 2]) - _dot3(out, 3, d0, d1, d2)
        h12 = _dot3(out, 1, out[2, 0], out[2, 1], out[2, 2]) - _dot3(out, 4, d0, d1, d2)
        h22 = _dot3(out, 2, out[2, 0], out[2, 1], out[2, 2]) - _dot3(out, 5, d0, d1, d2)
        det = h11 * h22 - h12 * h12
        # the gradient of ex ξ* + ey η* is (ex, ey) H⁻¹ ∂F/∂x = (c1, c2) · ∂F/∂x
        c1 = (ex * h22 - ey * h12) / det
        c2 = (ey * h11 - ex * h12) / det
        for k in range(3):
            tk = c1 * out[1, k] + c2 * out[2, k]
            dk = d0 if k == 0 else (d1 if k == 1 else d2)
            for a in range(ns):
                grad[3 * a + k] += phi[a] * tk
            for b in range(nm):
                grad[3 * (ns + b) + k] += -N[b] * tk + dk * (c1 * dN[b, 0] + c2 * dN[b, 1])
    return w * om * Phi, xi, eta, om * pr


@njit(parallel=True, cache=True)
def pair_forces(x, sfaces, mfaces, kind_m, pair_sf, pair_mf, pair_phi, pair_w, pair_xi, eps,
                delta, beta, open_side, want_tangent, fe, Ke, wp):
    """Penalty forces fe (na, 3(ns+nm)) and tangents Ke on the active pairs' nodes (slave face's
    first, then the master face's) and each pair's weighted pressure ω p into wp (MPa). Returns
    the penalty energy (N·mm)."""
    na = len(pair_sf)
    ns, nm = sfaces.shape[1], mfaces.shape[1]
    nd = 3 * (ns + nm)
    energy = np.zeros(na)
    h = 1e-30
    for p in prange(na):
        xs_nodes = x[sfaces[pair_sf[p]]]
        xm_nodes = x[mfaces[pair_mf[p]]]
        phi = pair_phi[p]
        N, dN, ddN, out = np.zeros(nm), np.zeros((nm, 2)), np.zeros((nm, 3)), np.zeros((6, 3))
        grad = np.empty(nd)
        e, xi, eta, wpr = _pair_gradient(xs_nodes, phi, xm_nodes, kind_m, pair_xi[p, 0],
                                         pair_xi[p, 1], pair_w[p], eps, delta, beta,
                                         open_side[pair_mf[p]], N, dN, ddN, out, grad)
        energy[p] = e
        wp[p] = wpr
        fe[p, :] = grad
        if not want_tangent:
            continue
        xsc = xs_nodes.astype(np.complex128)
        xmc = xm_nodes.astype(np.complex128)
        Nc, dNc, ddNc = np.zeros(nm, np.complex128), np.zeros((nm, 2), np.complex128), \
            np.zeros((nm, 3), np.complex128)
        outc = np.zeros((6, 3), np.complex128)
        gradc = np.zeros(nd, np.complex128)
        for j in range(nd):
            node, k = j // 3, j % 3
            if node < ns:
                xsc[node, k] += 1j * h
            else:
                xmc[node - ns, k] += 1j * h
            _pair_gradient(xsc, phi, xmc, kind_m, xi + 0j, eta + 0j, pair_w[p], eps, delta, beta,
                           open_side[pair_mf[p]], Nc, dNc, ddNc, outc, gradc)
            for i in range(nd):
                Ke[p, i, j] = gradc[i].imag / h
            if node < ns:
                xsc[node, k] -= 1j * h
            else:
                xmc[node - ns, k] -= 1j * h
        for i in range(nd):
            for j in range(i + 1, nd):
                s = 0.5 * (Ke[p, i, j] + Ke[p, j, i])
                Ke[p, i, j] = s
                Ke[p, j, i] = s
    return energy.sum()
