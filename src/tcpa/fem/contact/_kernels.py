"""The pairs' forces and tangents, numba-compiled: private to `Contact` (docs/model.md, "Contact
between turns": Tangent, Friction).

A pair's energy is w ω(ξ*) Φ(g) (w: the slave point's reference area, mm²; ω: the blending
weight, tcpa.fem.contact.law). Its force on the two faces' nodes is
∂/∂x [w ω Φ(g)] = w (ω Φ'(g) ∇g + Φ(g) ∂ω/∂ξ* ∇ξ*), with ∇g = (φ_s(ζ) n, -φ_m(ξ*) n) (exact at
the closest point, where ∂g/∂ξ = 0) and ∇ξ* from the projection's optimality condition; the
tangent is the complex-step derivative of that force through the projection (exact to
round-off), symmetrised.

With friction (μ > 0) a pair with an anchor ξ_a (the master face's point it stuck to at the last
converged state) adds the regularised Coulomb force of the slip chord g_T = x_m(ξ*) - x_m(ξ_a)
(mm): traction τ = ε_T r g_T with r = 1 while ε_T |g_T| <= μ p (stick) and r = μ p / (ε_T |g_T|)
beyond (slip: |τ| = μ p, the return map), p the pair's pressure (one pass, MPa). Its force is
w ω τ · ∂g_T/∂x (the blending weights share the traction among a point's faces, as they share
its pressure), and the pair's energy gains w ω ψ, ψ the incremental potential (N/mm: ½ ε_T |g_T|²
in stick, μ p |g_T| - (μ p)² / (2 ε_T) in slip). The tangent is again the complex-step derivative
of the force (r, p and ω included), and not symmetrised.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..elements import face_shape_into
from .law import blend_weight, penalty_law
from .projection import _dot3, _gap_ws


@njit(cache=True)
def _pair_gradient(xs_nodes, phi, xm_nodes, kind_m, xi0, eta0, w, eps, delta, beta, open_side, N,
                   dN, ddN, out, grad, mu, eps_t, xa, ya, has_anchor, Na, dNa, ddNa):
    """One pair's energy E = w ω(ξ*) (Φ(g) + ψ) (N·mm) and its force into grad (3(ns+nm),), in
    the coordinates' scalar type; friction (ψ, see the module docstring) where mu > 0 and
    has_anchor, the anchor (xa, ya) on the master face, with real work arrays Na, dNa, ddNa.
    Returns (E, ξ*, η*, ω p, r, ω |τ|), r the return map's ratio (1: stick or no friction)."""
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
    rr = 1.0 + 0.0 * g
    Ef = 0.0 * g
    tm = 0.0 * g
    if mu > 0.0 and has_anchor:
        face_shape_into(kind_m, xa, ya, Na, dNa, ddNa)
        t0, t1, t2 = out[0, 0], out[0, 1], out[0, 2]  # g_T = x_m(ξ*) - x_m(ξ_a)
        for b in range(nm):
            t0 -= Na[b] * xm_nodes[b, 0]
            t1 -= Na[b] * xm_nodes[b, 1]
            t2 -= Na[b] * xm_nodes[b, 2]
        q = t0 * t0 + t1 * t1 + t2 * t2
        lim = mu * pr
        if eps_t * eps_t * q.real > lim.real * lim.real:  # slip: back onto |τ| = μ p
            nq = np.sqrt(q)
            rr = lim / (eps_t * nq)
            psi = lim * nq - lim * lim / (2.0 * eps_t)
        else:
            psi = 0.5 * eps_t * q
        sc = w * om * eps_t * rr  # w ω τ = sc g_T
        for b in range(nm):
            k = 3 * (ns + b)
            dn = sc * (N[b] - Na[b])
            grad[k] += dn * t0
            grad[k + 1] += dn * t1
            grad[k + 2] += dn * t2
        ex += sc * _dot3(out, 1, t0, t1, t2)
        ey += sc * _dot3(out, 2, t0, t1, t2)
        Ef = w * om * psi
        tm = om * eps_t * rr * np.sqrt(q)
    if ex != 0.0 or ey != 0.0:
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
    return w * om * Phi + Ef, xi, eta, om * pr, rr, tm


@njit(parallel=True, cache=True)
def pair_forces(x, sfaces, mfaces, kind_m, pair_sf, pair_mf, pair_phi, pair_w, pair_xi, eps,
                delta, beta, open_side, want_tangent, fe, Ke, wp, mu, eps_t, pair_anchor, pair_has,
                anchor_out, slip_out, wt):
    """Penalty forces fe (na, 3(ns+nm)) and tangents Ke on the active pairs' nodes (slave face's
    first, then the master face's) and each pair's weighted pressure ω p into wp (MPa). Friction
    where mu > 0 (ε_T = eps_t, N/mm³) on the pairs with pair_has, anchored at pair_anchor (na, 2);
    each pair's anchor after the return map into anchor_out (ξ* where it had none) and whether
    it slips into slip_out, its weighted traction ω |τ| into wt (MPa). Returns the energy (N·mm; with friction its incremental potential)."""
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
        Na, dNa, ddNa = np.zeros(nm), np.zeros((nm, 2)), np.zeros((nm, 3))
        grad = np.empty(nd)
        xa, ya, has = pair_anchor[p, 0], pair_anchor[p, 1], pair_has[p]
        e, xi, eta, wpr, rr, wt[p] = _pair_gradient(xs_nodes, phi, xm_nodes, kind_m, pair_xi[p, 0],
                                             pair_xi[p, 1], pair_w[p], eps, delta, beta,
                                             open_side[pair_mf[p]], N, dN, ddN, out, grad, mu, eps_t,
                                             xa, ya, has, Na, dNa, ddNa)
        energy[p] = e
        wp[p] = wpr
        fe[p, :] = grad
        if has:  # the return map: the anchor follows a slipping point to within μ p / ε_T
            anchor_out[p, 0], anchor_out[p, 1] = xi - rr * (xi - xa), eta - rr * (eta - ya)
        else:
            anchor_out[p, 0], anchor_out[p, 1] = xi, eta
        slip_out[p] = rr < 1.0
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
                           open_side[pair_mf[p]], Nc, dNc, ddNc, outc, gradc, mu, eps_t, xa, ya, has,
                           Na, dNa, ddNa)
            for i in range(nd):
                Ke[p, i, j] = gradc[i].imag / h
            if node < ns:
                xsc[node, k] -= 1j * h
            else:
                xmc[node - ns, k] -= 1j * h
        if mu > 0.0:  # friction: not symmetric
            continue
        for i in range(nd):
            for j in range(i + 1, nd):
                s = 0.5 * (Ke[p, i, j] + Ke[p, j, i])
                Ke[p, i, j] = s
                Ke[p, j, i] = s
    return energy.sum()
