"""The pairs' forces and tangents, numba-compiled: private to `Contact` (docs/model.md, "Contact
between turns": Tangent, Friction).

A pair's energy is w ω(ξ*) Φ(g) (w: the slave point's reference area, mm²; ω: the blending
weight, tcpa.fem.contact.law). Its force on the two faces' nodes is
∂/∂x [w ω Φ(g)] = w (ω Φ'(g) ∇g + Φ(g) ∂ω/∂ξ* ∇ξ*), with ∇g = (φ_s(ζ) n, -φ_m(ξ*) n) (exact at
the closest point, where ∂g/∂ξ = 0) and ∇ξ* from the projection's optimality condition.

With friction (μ > 0) a pair with an anchor ξ_a (the master face's point it stuck to at the last
converged state) adds the regularised Coulomb force of the slip chord g_T = x_m(ξ*) - x_m(ξ_a)
(mm): traction τ = ε_T r g_T with r = 1 while ε_T |g_T| <= μ p (stick) and r = μ p / (ε_T |g_T|)
beyond (slip: |τ| = μ p, the return map), p the pair's pressure (one pass, MPa). Its force is
w ω τ · ∂g_T/∂x (the blending weights share the traction among a point's faces, as they share
its pressure), and the pair's energy gains w ω ψ, ψ the incremental potential (N/mm: ½ ε_T |g_T|²
in stick, μ p |g_T| - (μ p)² / (2 ε_T) in slip).

Tangent: the derivative of that force, in closed form (_pair_tangent), at the converged closest
point. With d = x_s - x_m(ξ*) and H_ij = x_m,i · x_m,j - d · x_m,ij (the projection's Newton
matrix), a motion δ of the nodes gives δg = n · (δx_s - δx_m) and H δξ* = (δx_s - δx_m) · x_m,i
+ d · δx_m,i; a second motion Δ turns the tangents x_m,i by Δx_m,i + x_m,ij Δξ* and the normal
by Δn = -A^ij (n · Δ(x_m,j)) x_m,i (A the face's metric), so that
Δδg = Δn · (δx_s - δx_m) - n · δx_m,i Δξ*_i, and H ΔΔξ* = Δ(right-hand side) - ΔH δξ*, where ΔH
needs the face map's third derivatives (quad8, quad9). Frictionless, the tangent is the energy's
Hessian w [ω Φ'' δg Δg + Φ' (ω,i Δξ*_i δg + ω,i δξ*_i Δg) + ω Φ' Δδg + Φ (ω,ij δξ*_i Δξ*_j
+ ω,i ΔΔξ*_i)], symmetric (one triangle is computed); with friction it gains
w [ω,i Δξ*_i τ · δg_T + ω Δτ · δg_T + ω τ · Δδg_T], Δτ = ε_T Δg_T in stick and
μ p' Δg t + (μ p / |g_T|)(I - t tᵀ) Δg_T in slip (t = g_T / |g_T|), and is not symmetric.
Checked against central differences of the force (tests/fem/test_contact_tangent.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..elements import face_shape_into, face_third_into
from .law import blend_curvature, blend_weight, penalty_law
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


@njit(cache=True)
def _v3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _inv2(M):
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    R = np.empty((2, 2))
    R[0, 0], R[0, 1], R[1, 0], R[1, 1] = M[1, 1] / det, -M[0, 1] / det, -M[1, 0] / det, M[0, 0] / det
    return R


@njit(cache=True)
def _pair_tangent(xs_nodes, phi, xm_nodes, kind_m, xi, eta, w, eps, delta, beta, open_side, mu,
                  eps_t, has_anchor, slip, N, dN, ddN, dddN, out, Na, K):
    """One pair's tangent K (3(ns+nm), 3(ns+nm)) = ∂(force)/∂x at the closest point (ξ*, η*) =
    (xi, eta), the force of _pair_gradient, in closed form (module docstring, "Tangent"). Takes
    what that force's evaluation left: the face map at ξ* in N, dN, ddN, out, the anchor's shape
    functions in Na (with friction) and whether the pair slips."""
    ns, nm = xs_nodes.shape[0], xm_nodes.shape[0]
    nd = 3 * (ns + nm)
    face_third_into(kind_m, xi, eta, dddN)
    m3 = np.zeros((4, 3))  # x_m,ξξξ x_m,ξξη x_m,ξηη x_m,ηηη
    for b in range(nm):
        for q in range(4):
            for k in range(3):
                m3[q, k] += dddN[b, q] * xm_nodes[b, k]
    d = -out[0].copy()  # d = x_s - x_m(ξ*)
    for a in range(ns):
        for k in range(3):
            d[k] += phi[a] * xs_nodes[a, k]
    nv = np.array([out[1, 1] * out[2, 2] - out[1, 2] * out[2, 1],
                   out[1, 2] * out[2, 0] - out[1, 0] * out[2, 2],
                   out[1, 0] * out[2, 1] - out[1, 1] * out[2, 0]])
    n = nv / np.sqrt(_v3(nv, nv))
    g = _v3(d, n)
    pr, dpr, Phi = penalty_law(g, eps, delta)
    # H = A - d · x_m,ij (A the metric): ∂F/∂ξ of the optimality condition F_i = d · x_m,i = 0
    A = np.empty((2, 2))
    H = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            A[i, j] = _v3(out[1 + i], out[1 + j])
            H[i, j] = A[i, j] - _v3(d, out[3 + i + j])
    Ai = _inv2(A)
    Hi = _inv2(H)
    # ω and its first and second derivatives in (ξ, η)
    if beta > 0.0:
        Sx, dSx = blend_weight(xi, beta, open_side[0], open_side[1])
        Sy, dSy = blend_weight(eta, beta, open_side[2], open_side[3])
        ddSx = blend_curvature(xi, beta, open_side[0], open_side[1])
        ddSy = blend_curvature(eta, beta, open_side[2], open_side[3])
    else:
        Sx, dSx, Sy, dSy, ddSx, ddSy = 1.0, 0.0, 1.0, 0.0, 0.0, 0.0
    om = Sx * Sy
    om1 = np.array([dSx * Sy, Sx * dSy])
    om2 = np.array([[ddSx * Sy, dSx * dSy], [dSx * dSy, Sx * ddSy]])
    # a DOF j (node, component k) moves x_s by cs e_k (cs = φ_a) or x_m by N_b e_k (cs = -N_b),
    # x_m,i by c[i] e_k, x_m,ij by cc[i + j] e_k, the anchor's point by ca e_k
    comp = np.empty(nd, np.int64)
    cs = np.zeros(nd)
    cN = np.zeros(nd)
    ca = np.zeros(nd)
    c = np.zeros((nd, 2))
    cc = np.zeros((nd, 3))
    fric = mu > 0.0 and has_anchor
    for j in range(nd):
        node, k = j // 3, j % 3
        comp[j] = k
        if node < ns:
            cs[j] = phi[node]
        else:
            b = node - ns
            cs[j], cN[j] = -N[b], N[b]
            ca[j] = Na[b] if fric else 0.0
            c[j, 0], c[j, 1] = dN[b, 0], dN[b, 1]
            cc[j, 0], cc[j, 1], cc[j, 2] = ddN[b, 0], ddN[b, 1], ddN[b, 2]
    # first variations: δg = n · (δx_s - δx_m), δξ* = H⁻¹ (δ(x_s - x_m) · x_m,i + d · δx_m,i)
    dg = np.empty(nd)
    dxi = np.empty((nd, 2))
    for j in range(nd):
        k = comp[j]
        dg[j] = cs[j] * n[k]
        r0 = cs[j] * out[1, k] + c[j, 0] * d[k]
        r1 = cs[j] * out[2, k] + c[j, 1] * d[k]
        dxi[j, 0] = Hi[0, 0] * r0 + Hi[0, 1] * r1
        dxi[j, 1] = Hi[1, 0] * r0 + Hi[1, 1] * r1
    # along DOF l: Δ(x_m,i) (tangents at the moving ξ*), Δd, Δn, Δ(x_m,ij), ΔH
    Dm = np.zeros((nd, 2, 3))
    Dd = np.zeros((nd, 3))
    Dn = np.zeros((nd, 3))
    Dmm = np.zeros((nd, 3, 3))
    dH = np.zeros((nd, 2, 2))
    for l in range(nd):
        k = comp[l]
        for i in range(2):
            for q in range(3):
                Dm[l, i, q] = out[3 + i, q] * dxi[l, 0] + out[4 + i, q] * dxi[l, 1]
            Dm[l, i, k] += c[l, i]
        for q in range(3):
            Dd[l, q] = -out[1, q] * dxi[l, 0] - out[2, q] * dxi[l, 1]
        Dd[l, k] += cs[l]
        t0, t1 = _v3(n, Dm[l, 0]), _v3(n, Dm[l, 1])  # Δn · x_m,i = -n · Δ(x_m,i)
        u0 = -(Ai[0, 0] * t0 + Ai[0, 1] * t1)
        u1 = -(Ai[1, 0] * t0 + Ai[1, 1] * t1)
        for q in range(3):
            Dn[l, q] = u0 * out[1, q] + u1 * out[2, q]
        for r in range(3):
            for q in range(3):
                Dmm[l, r, q] = m3[r, q] * dxi[l, 0] + m3[r + 1, q] * dxi[l, 1]
            Dmm[l, r, k] += cc[l, r]
        for i in range(2):
            for j in range(2):
                dH[l, i, j] = _v3(Dm[l, i], out[1 + j]) + _v3(out[1 + i], Dm[l, j]) \
                    - _v3(Dd[l], out[3 + i + j]) - _v3(d, Dmm[l, i + j])
    # friction: the slip chord g_T = x_m(ξ*) - x_m(ξ_a), its variations, the traction τ
    gT = np.zeros(3)
    dgT = np.zeros((nd, 3))
    tau = np.zeros(3)
    ngT = 0.0
    th = np.zeros(3)  # in slip: g_T / |g_T|
    if fric:
        for k in range(3):
            gT[k] = out[0, k]
            for b in range(nm):
                gT[k] -= Na[b] * xm_nodes[b, k]
        for j in range(nd):
            for k in range(3):
                dgT[j, k] = out[1, k] * dxi[j, 0] + out[2, k] * dxi[j, 1]
            dgT[j, comp[j]] += cN[j] - ca[j]
        lim = mu * pr
        ngT = np.sqrt(_v3(gT, gT))
        for k in range(3):
            tau[k] = (lim / ngT if slip else eps_t) * gT[k]
            th[k] = gT[k] / ngT if slip else 0.0
    Phi1, Phi2 = -pr, -dpr  # Φ', Φ''
    dR = np.empty(2)
    for j in range(nd):
        k = comp[j]
        omj = om1[0] * dxi[j, 0] + om1[1] * dxi[j, 1]
        tauj = _v3(tau, dgT[j])
        for l in range(0 if fric else j, nd):  # frictionless: symmetric, one triangle
            oml = om1[0] * dxi[l, 0] + om1[1] * dxi[l, 1]
            tj = c[j, 0] * dxi[l, 0] + c[j, 1] * dxi[l, 1]  # Δ(δx_m) = tj e_k
            ddg = Dn[l, k] * cs[j] - n[k] * tj
            # ΔΔξ* = H⁻¹ (ΔR - ΔH δξ*), R_i the right-hand side of δξ*
            for i in range(2):
                ci0, ci1 = cc[j, i], cc[j, i + 1]
                dR[i] = -out[1 + i, k] * tj + cs[j] * Dm[l, i, k] + Dd[l, k] * c[j, i] \
                    + d[k] * (ci0 * dxi[l, 0] + ci1 * dxi[l, 1]) \
                    - dH[l, i, 0] * dxi[j, 0] - dH[l, i, 1] * dxi[j, 1]
            dd0 = Hi[0, 0] * dR[0] + Hi[0, 1] * dR[1]
            dd1 = Hi[1, 0] * dR[0] + Hi[1, 1] * dR[1]
            om_jl = om2[0, 0] * dxi[j, 0] * dxi[l, 0] + om2[0, 1] * (dxi[j, 0] * dxi[l, 1]
                                                                      + dxi[j, 1] * dxi[l, 0]) \
                + om2[1, 1] * dxi[j, 1] * dxi[l, 1]
            v = om * Phi2 * dg[j] * dg[l] + Phi1 * (oml * dg[j] + omj * dg[l]) + om * Phi1 * ddg \
                + Phi * (om_jl + om1[0] * dd0 + om1[1] * dd1)
            if fric:
                # Δτ: stick ε_T Δg_T; slip μ p' Δg t + (μ p / |g_T|) (I - t tᵀ) Δg_T
                if slip:
                    s1 = (mu * dpr * dg[l]) * (_v3(th, dgT[j]))
                    s2 = (mu * pr / ngT) * (_v3(dgT[l], dgT[j]) - (_v3(th, dgT[l])) * (_v3(th, dgT[j])))
                    dtau_j = s1 + s2
                else:
                    dtau_j = eps_t * (_v3(dgT[l], dgT[j]))
                # Δ(δg_T) = tj e_k + Δ(x_m,i) δξ*_i + x_m,i ΔΔξ*_i
                ddgT = tau[k] * tj
                for q in range(3):
                    ddgT += tau[q] * (Dm[l, 0, q] * dxi[j, 0] + Dm[l, 1, q] * dxi[j, 1]
                                      + out[1, q] * dd0 + out[2, q] * dd1)
                v += oml * tauj + om * (dtau_j + ddgT)
            K[j, l] = w * v
            if not fric:
                K[l, j] = w * v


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
    for p in prange(na):
        xs_nodes = x[sfaces[pair_sf[p]]]
        xm_nodes = x[mfaces[pair_mf[p]]]
        phi = pair_phi[p]
        N, dN, ddN, out = np.zeros(nm), np.zeros((nm, 2)), np.zeros((nm, 3)), np.zeros((6, 3))
        Na, dNa, ddNa = np.zeros(nm), np.zeros((nm, 2)), np.zeros((nm, 3))
        dddN = np.zeros((nm, 4))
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
        _pair_tangent(xs_nodes, phi, xm_nodes, kind_m, xi, eta, pair_w[p], eps, delta, beta,
                      open_side[pair_mf[p]], mu, eps_t, has, rr < 1.0, N, dN, ddN, dddN, out, Na,
                      Ke[p])
    return energy.sum()
