"""Frictionless self-contact of the fiber surface: penalty, Gauss point to surface (DESIGN §5).

Every outer face of the mesh (the end caps excepted) is both slave and master (two-pass). At
each slave point — the 3x3 Gauss points of a quad8 or quad9 face, 6 points of a tri6 face — the
closest point ξ* on every candidate master face is found by Newton's method, and the signed gap is
g = (x_s - x_m(ξ*)) · n(ξ*), n the master's outward unit normal. The pressure of one pass is
p(g) = -ε_N g for g <= -δ, ε_N (δ - g)² / (4δ) for |g| < δ and 0 for g >= δ (ε_N: penalty,
N/mm³; δ: smoothing, mm): the plain penalty law with its kink at g = 0 rounded over ±δ, so that
the residual is C¹ and Newton does not chatter on points that touch with next to no force. The
energy is Φ(g) dA with Φ' = -p (dA: the slave point's reference area, mm²); the force on the two
faces' nodes is -p dA ∇g with ∇g = (φ_s(ζ) n, -φ_m(ξ*) n) (exact at the closest point, where
∂g/∂ξ = 0), times the blending weight below; the tangent is the complex-step derivative of the
force through the projection (exact to round-off), symmetrised. With both surfaces slave and
master each contact is counted from both sides: the contact pressure is twice one pass's
(weighted) p, and the total contact force the sum of ω p dA over all pairs.

Candidates come from a k-d tree of the faces' current centres (rebuilt at every evaluation: the
search follows the deformation): face pairs whose bounding spheres come within the search
distance. Pairs on the same fiber closer than
`exclusion` (mm of arc length) are never candidates, so a face does not contact its neighbours.
Quad8 and quad9 surfaces (the swept mesh, hex20 or hex27) are blended across face edges.
Neighbouring faces meet at a small kink, so where a slave point's closest point crosses from one
face to the next the gap is continuous but its gradient (the normal) is not, and at a dented
(concave) edge not even the gap: with one face per point the force jumps there, and Newton cycled
without end on closed coils (period two, at the two deepest points, where the fiber's end corner
dents the next turn). So a slave point pairs with every candidate face whose projection lies
within BLEND of it (in ξ) and whose gap is within the search distance of the nearest one, and each
pair's energy is weighted by ω(ξ*, η*) = S(ξ*) S(η*), S the quintic smoothstep from 1 at
|ξ| <= 1 - BLEND to 0 at |ξ| >= 1 + BLEND, S(1 - t) + S(1 + t) = 1: on a regular grid of faces the weights
of a point's faces sum to one, and the energy w Σ_f ω_f Φ(g_f) is C² across edges and corners.
Away from the edges (|ξ|, |η| <= 1 - BLEND) a single face carries the point as before. The force
of a pair is ∂/∂x [w ω Φ(g)] = w (ω Φ'(g) ∇g + Φ(g) ∂ω/∂ξ* ∇ξ*), ∇ξ* from the projection's
optimality condition; the tangent is the complex-step derivative of that force. The weights make a
smoothed surface of the faceted one: where faces meet at an angle θ the blended gap differs from
the nearest face's by about |g| θ, within BLEND of the edge.

Tri6 surfaces (tet meshes) are not blended: a slave point takes the closest master point whose
ξ* lies on a face; only where none does, one within INSIDE_TOL outside a face (the convex
edges between faces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from scipy.spatial import cKDTree

__all__ = ["ContactSurface", "Contact", "ContactResult", "outer_surface"]

QUAD8, TRI6, QUAD9 = 0, 1, 2
# a projection counts as on a face up to this far outside it (in ξ): at the convex edges between
# faces no slave point falls through the gap between the faces' normal cones
INSIDE_TOL = 0.05
# quadrilateral faces blend over ±BLEND (in ξ) about their edges (see the module docstring)
BLEND = 0.2
_FACES = {  # per element kind: faces as (corners..., mid-edge nodes...), VTK node order
    "hexahedron20": [(0, 1, 2, 3, 8, 9, 10, 11), (4, 5, 6, 7, 12, 13, 14, 15),
                     (0, 1, 5, 4, 8, 17, 12, 16), (1, 2, 6, 5, 9, 18, 13, 17),
                     (2, 3, 7, 6, 10, 19, 14, 18), (3, 0, 4, 7, 11, 16, 15, 19)],
    "wedge15": [(0, 1, 4, 3, 6, 13, 9, 12), (1, 2, 5, 4, 7, 14, 10, 13), (2, 0, 3, 5, 8, 12, 11, 14),
                (0, 1, 2, 6, 7, 8), (3, 4, 5, 9, 10, 11)],
    "hexahedron27": [(0, 1, 2, 3, 8, 9, 10, 11, 24), (4, 5, 6, 7, 12, 13, 14, 15, 25),
                     (0, 1, 5, 4, 8, 17, 12, 16, 22), (1, 2, 6, 5, 9, 18, 13, 17, 21),
                     (2, 3, 7, 6, 10, 19, 14, 18, 23), (3, 0, 4, 7, 11, 16, 15, 19, 20)],
    "wedge18": [(0, 1, 4, 3, 6, 13, 9, 12, 15), (1, 2, 5, 4, 7, 14, 10, 13, 16),
                (2, 0, 3, 5, 8, 12, 11, 14, 17), (0, 1, 2, 6, 7, 8), (3, 4, 5, 9, 10, 11)],
    "tetra10": [(0, 1, 2, 4, 5, 6), (0, 1, 3, 4, 8, 7), (1, 2, 3, 5, 9, 8), (2, 0, 3, 6, 7, 9)],
}
_FLIP = {8: [0, 3, 2, 1, 7, 6, 5, 4], 9: [0, 3, 2, 1, 7, 6, 5, 4, 8], 6: [0, 2, 1, 5, 4, 3]}
_KIND_OF_SIZE = {8: QUAD8, 9: QUAD9, 6: TRI6}


def _face_rule(kind: int) -> tuple[np.ndarray, np.ndarray]:
    """Slave points (ζ) and weights on the reference face."""
    if kind != TRI6:
        g, w = np.polynomial.legendre.leggauss(3)
        Z = np.array([(a, b) for b in g for a in g])
        W = np.array([wa * wb for wb in w for wa in w])
        return Z, W
    a, b = 0.445948490915965, 0.091576213509771
    wa, wb = 0.223381589678011 / 2, 0.109951743655322 / 2
    Z = np.array([(a, a), (1 - 2 * a, a), (a, 1 - 2 * a), (b, b), (1 - 2 * b, b), (b, 1 - 2 * b)])
    return Z, np.array([wa] * 3 + [wb] * 3)


@njit(cache=True)
def _shape(kind, xi, eta, z):
    """Face shape functions N (n,), ∂N/∂(ξ,η) (n, 2) and second derivatives (n, 3: ξξ, ξη, ηη);
    z: a zero of the working scalar type (float or complex)."""
    n = 8 if kind == 0 else (9 if kind == 2 else 6)
    N, d, dd = np.zeros(n) + z, np.zeros((n, 2)) + z, np.zeros((n, 3)) + z
    _shape_into(kind, xi, eta, N, d, dd)
    return N, d, dd


@njit(cache=True)
def _shape_into(kind, xi, eta, N, d, dd):
    """_shape into given arrays (of the working scalar type), every entry written."""
    z = 0.0 * xi
    if kind == 0:
        cs = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))
        for i in range(4):
            a, b = cs[i]
            N[i] = 0.25 * (1 + a * xi) * (1 + b * eta) * (a * xi + b * eta - 1)
            d[i, 0] = 0.25 * a * (1 + b * eta) * (2 * a * xi + b * eta)
            d[i, 1] = 0.25 * b * (1 + a * xi) * (a * xi + 2 * b * eta)
            dd[i, 0] = 0.5 * (1 + b * eta)
            dd[i, 1] = 0.25 * a * b * (2 * a * xi + 2 * b * eta + 1)
            dd[i, 2] = 0.5 * (1 + a * xi)
        N[4] = 0.5 * (1 - xi * xi) * (1 - eta)
        d[4, 0], d[4, 1] = -xi * (1 - eta), -0.5 * (1 - xi * xi)
        dd[4, 0], dd[4, 1], dd[4, 2] = -(1 - eta), xi, 0.0 * z
        N[5] = 0.5 * (1 + xi) * (1 - eta * eta)
        d[5, 0], d[5, 1] = 0.5 * (1 - eta * eta), -eta * (1 + xi)
        dd[5, 0], dd[5, 1], dd[5, 2] = 0.0 * z, -eta, -(1 + xi)
        N[6] = 0.5 * (1 - xi * xi) * (1 + eta)
        d[6, 0], d[6, 1] = -xi * (1 + eta), 0.5 * (1 - xi * xi)
        dd[6, 0], dd[6, 1], dd[6, 2] = -(1 + eta), -xi, 0.0 * z
        N[7] = 0.5 * (1 - xi) * (1 - eta * eta)
        d[7, 0], d[7, 1] = -0.5 * (1 - eta * eta), -eta * (1 - xi)
        dd[7, 0], dd[7, 1], dd[7, 2] = 0.0 * z, eta, -(1 - xi)
        return
    if kind == 2:  # biquadratic Lagrange: products of 1D quadratics l_-1, l_0, l_1
        lx = (0.5 * xi * (xi - 1), 1 - xi * xi, 0.5 * xi * (xi + 1))
        ly = (0.5 * eta * (eta - 1), 1 - eta * eta, 0.5 * eta * (eta + 1))
        dx = (xi - 0.5, -2 * xi, xi + 0.5)
        dy = (eta - 0.5, -2 * eta, eta + 0.5)
        ddx = (1.0 + z, -2.0 + z, 1.0 + z)
        # node a at (i, j) in {0, 1, 2}² (ξ = i - 1, η = j - 1): corners, mid-sides, centre
        ij = ((0, 0), (2, 0), (2, 2), (0, 2), (1, 0), (2, 1), (1, 2), (0, 1), (1, 1))
        for a in range(9):
            i, j = ij[a]
            N[a] = lx[i] * ly[j]
            d[a, 0], d[a, 1] = dx[i] * ly[j], lx[i] * dy[j]
            dd[a, 0], dd[a, 1], dd[a, 2] = ddx[i] * ly[j], dx[i] * dy[j], lx[i] * ddx[j]
        return
    dd[:, :] = z
    d[1, 1] = d[2, 0] = z
    L = 1 - xi - eta
    N[0], N[1], N[2] = L * (2 * L - 1), xi * (2 * xi - 1), eta * (2 * eta - 1)
    N[3], N[4], N[5] = 4 * L * xi, 4 * xi * eta, 4 * eta * L
    d[0, 0] = d[0, 1] = 1 - 4 * L
    d[1, 0], d[2, 1] = 4 * xi - 1, 4 * eta - 1
    d[3, 0], d[3, 1] = 4 * (L - xi), -4 * xi
    d[4, 0], d[4, 1] = 4 * eta, 4 * xi
    d[5, 0], d[5, 1] = -4 * eta, 4 * (L - eta)
    dd[0, 0] = dd[0, 1] = dd[0, 2] = 4.0 + z
    dd[1, 0], dd[2, 2] = 4.0 + z, 4.0 + z
    dd[3, 0], dd[3, 1] = -8.0 + z, -4.0 + z
    dd[4, 1] = 4.0 + z
    dd[5, 1], dd[5, 2] = -4.0 + z, -8.0 + z
    return


@njit(cache=True)
def _inside(kind, xi, eta, tol):
    if kind != 1:
        return abs(xi) <= 1 + tol and abs(eta) <= 1 + tol
    return xi >= -tol and eta >= -tol and xi + eta <= 1 + tol


@njit(cache=True)
def _face_map_into(kind, xi, eta, nodes, N, dN, ddN, out):
    """The face map of a face with nodes (n, 3) at (ξ, η) into out (6, 3): the point x, its
    tangents x,ξ x,η and second derivatives x,ξξ x,ξη x,ηη; N, dN, ddN: work arrays (_shape_into)."""
    _shape_into(kind, xi, eta, N, dN, ddN)
    out[:, :] = 0.0 * xi
    for b in range(nodes.shape[0]):
        for k in range(3):
            xb = nodes[b, k]
            out[0, k] += N[b] * xb
            out[1, k] += dN[b, 0] * xb
            out[2, k] += dN[b, 1] * xb
            out[3, k] += ddN[b, 0] * xb
            out[4, k] += ddN[b, 1] * xb
            out[5, k] += ddN[b, 2] * xb


@njit(cache=True)
def _dot3(out, i, v0, v1, v2):
    return out[i, 0] * v0 + out[i, 1] * v1 + out[i, 2] * v2


@njit(cache=True)
def _gap_ws(xs_nodes, phi_s, xm_nodes, kind_m, xi0, eta0, N, dN, ddN, out):
    """Closest point of the slave point Σ φ_s x_s on the master face, and the gap there, with
    work arrays N, dN, ddN, out (see _face_map_into) of the coordinates' scalar type (complex for
    the complex-step derivative: the Newton iterations then also converge the derivative); on
    return they hold the face map at ξ*. Returns (g, ξ*, η*, n0, n1, n2), n the unit normal."""
    z = 0.0 * xs_nodes[0, 0]
    s0, s1, s2 = z, z, z
    for a in range(xs_nodes.shape[0]):
        s0 += phi_s[a] * xs_nodes[a, 0]
        s1 += phi_s[a] * xs_nodes[a, 1]
        s2 += phi_s[a] * xs_nodes[a, 2]
    xi, eta = xi0 + z, eta0 + z
    for it in range(40):
        _face_map_into(kind_m, xi, eta, xm_nodes, N, dN, ddN, out)
        d0, d1, d2 = s0 - out[0, 0], s1 - out[0, 1], s2 - out[0, 2]
        r1, r2 = -_dot3(out, 1, d0, d1, d2), -_dot3(out, 2, d0, d1, d2)
        g11 = _dot3(out, 1, out[1, 0], out[1, 1], out[1, 2])
        g12 = _dot3(out, 1, out[2, 0], out[2, 1], out[2, 2])
        g22 = _dot3(out, 2, out[2, 0], out[2, 1], out[2, 2])
        h11, h12, h22 = g11 - _dot3(out, 3, d0, d1, d2), g12 - _dot3(out, 4, d0, d1, d2), \
            g22 - _dot3(out, 5, d0, d1, d2)
        det = h11 * h22 - h12 * h12
        if det.real <= 0.0:  # far outside the face's convex region: Gauss–Newton step
            h11, h12, h22 = g11, g12, g22
            det = h11 * h22 - h12 * h12
        dxi = (h22 * r1 - h12 * r2) / det
        deta = (h11 * r2 - h12 * r1) / det
        step = max(abs(dxi.real), abs(deta.real))
        if step > 0.5:  # damp wild first steps
            dxi, deta = dxi * (0.5 / step), deta * (0.5 / step)
        xi, eta = xi - dxi, eta - deta
        if step < 1e-13 and it > 1:
            break
        # off this face (another face's point): far off, or still well outside after 3 steps
        if abs(xi.real) > 3.0 or abs(eta.real) > 3.0 or (it >= 2 and not _inside(kind_m, xi.real, eta.real, 0.5)):
            break
    _face_map_into(kind_m, xi, eta, xm_nodes, N, dN, ddN, out)
    n0 = out[1, 1] * out[2, 2] - out[1, 2] * out[2, 1]
    n1 = out[1, 2] * out[2, 0] - out[1, 0] * out[2, 2]
    n2 = out[1, 0] * out[2, 1] - out[1, 1] * out[2, 0]
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    g = (s0 - out[0, 0]) * n0 + (s1 - out[0, 1]) * n1 + (s2 - out[0, 2]) * n2
    return g, xi, eta, n0, n1, n2


@njit(parallel=True, cache=True)
def project_candidates(x, sfaces, phi, pt_face, pt_q, mfaces, kind_m, cand_pt, cand_face):
    """Gap, ξ*, η* and whether ξ* lies on the face, for each (slave point, master face) candidate."""
    nc = len(cand_pt)
    g = np.empty(nc)
    xi = np.empty(nc)
    eta = np.empty(nc)
    inside = np.empty(nc, dtype=np.bool_)
    x0 = 1.0 / 3.0 if kind_m == 1 else 0.0
    nm = mfaces.shape[1]
    chunks = max(1, min(nc, 64))
    for t in prange(chunks):  # work arrays once per chunk, not per projection
        N, dN, ddN, out = np.zeros(nm), np.zeros((nm, 2)), np.zeros((nm, 3)), np.zeros((6, 3))
        for c in range(t * nc // chunks, (t + 1) * nc // chunks):
            p = cand_pt[c]
            xs_nodes = x[sfaces[pt_face[p]]]
            xm_nodes = x[mfaces[cand_face[c]]]
            gc, a, b, _, _, _ = _gap_ws(xs_nodes, phi[pt_q[p]], xm_nodes, kind_m, x0, x0, N, dN, ddN, out)
            g[c], xi[c], eta[c] = gc, a, b
            inside[c] = _inside(kind_m, a, b, INSIDE_TOL)
    return g, xi, eta, inside


@njit(cache=True)
def penalty_law(g, eps, delta):
    """(p, dp/dg, Φ): one pass's pressure (MPa), its slope and the energy density (N/mm) at gap g
    (mm; float or complex: the branch follows the real part)."""
    gr = g.real
    if gr <= -delta:
        return -eps * g, -eps + 0.0 * g, eps * (2.0 / 3.0 * delta * delta + 0.5 * (g * g - delta * delta))
    if gr >= delta:
        return 0.0 * g, 0.0 * g, 0.0 * g
    t = delta - g
    return eps * t * t / (4.0 * delta), -eps * t / (2.0 * delta), eps * t * t * t / (12.0 * delta)


@njit(cache=True)
def blend_weight(t, beta, lo_open, hi_open):
    """(S, dS/dt): the quintic smoothstep in a face coordinate t (float or complex), 1 for
    |t| <= 1 - β, 0 for |t| >= 1 + β, with S(1 - u) + S(1 + u) = 1 about the edge; towards an
    open side (lo_open: t = -1, hi_open: t = 1; no neighbouring face) 1 up to the edge and 0 from
    1 + β on."""
    sg = 1.0 if t.real >= 0.0 else -1.0
    open_ = hi_open if sg > 0.0 else lo_open
    a = abs(t.real)
    start, width = (1.0, beta) if open_ else (1.0 - beta, 2.0 * beta)
    if a <= start:
        return 1.0 + 0.0 * t, 0.0 * t
    if a >= 1.0 + beta:
        return 0.0 * t, 0.0 * t
    u = (start + width - sg * t) / width
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u), \
        -sg / width * 30.0 * u * u * (1.0 - u) * (1.0 - u)


@njit(cache=True)
def blend_weights(xi, eta, beta, open_side):
    """ω = S(ξ) S(η) (blend_weight) for arrays of face coordinates; open_side (n, 4) per entry."""
    om = np.empty(len(xi))
    for c in range(len(xi)):
        o = open_side[c]
        om[c] = blend_weight(xi[c], beta, o[0], o[1])[0] * blend_weight(eta[c], beta, o[2], o[3])[0]
    return om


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


@dataclass(frozen=True)
class ContactSurface:
    """The outer surface: faces with outward normals, their slave points and exclusion data."""

    faces: np.ndarray  #: (nf, nfn) node indices, ordered so that the normal points outward
    kind: int  #: QUAD8, QUAD9 or TRI6
    arc: np.ndarray  #: (nf,) mm, arc-length coordinate of each face's centre along its fiber
    body: np.ndarray  #: (nf,) fiber id (faces of different fibers never exclude each other)
    zeta: np.ndarray  #: (nq, 2) slave points on the reference face
    phi: np.ndarray  #: (nq, nfn) shape functions there
    weight: np.ndarray  #: (nf, nq) mm², reference area of each slave point
    #: (nf, 4) bool: the face's sides ξ = -1, ξ = 1, η = -1, η = 1 (quad8/9) that no other face
    #: shares (at the end caps): blending keeps the full weight up to them (all False for tri6)
    open_side: np.ndarray


def outer_surface(nodes: np.ndarray, blocks, end_nodes: np.ndarray, node_arc: np.ndarray,
                  node_body: np.ndarray | None = None) -> ContactSurface:
    """Boundary faces of the mesh that are not end caps (faces with every node in end_nodes).

    Args:
        nodes: (n, 3) mm reference coordinates; blocks: mesh.ElementBlock's; node_arc: (n,) mm,
        arc-length coordinate of each node's section; node_body: (n,) fiber id (default 0).
    """
    body_of = np.zeros(len(nodes), dtype=np.int64) if node_body is None else np.asarray(node_body)
    faces, owners = [], []
    for b in blocks:
        centroid = nodes[b.connectivity].mean(axis=1)
        for local in _FACES[b.kind]:
            faces.append(b.connectivity[:, list(local)])
            owners.append(centroid)
    by_size: dict[int, list] = {}
    for f, o in zip(faces, owners):
        by_size.setdefault(f.shape[1], []).append((f, o))
    on_end = np.zeros(len(nodes), dtype=bool)
    on_end[end_nodes] = True
    found = []
    corner_counts = {8: 4, 9: 4, 6: 3}
    all_keys = []
    for size, parts in by_size.items():
        nc = corner_counts[size]
        F = np.vstack([p[0] for p in parts])
        O = np.vstack([p[1] for p in parts])
        all_keys.append((size, F, O, np.sort(F[:, :nc], axis=1)))
    # a face is on the boundary if no other face (of any element) has the same corner set
    counts: dict[tuple, int] = {}
    for _, _, _, keys in all_keys:
        for k in map(tuple, keys):
            counts[k] = counts.get(k, 0) + 1
    for size, F, O, keys in all_keys:
        once = np.array([counts[tuple(k)] == 1 for k in keys], dtype=bool)
        outer = once & ~on_end[F].all(axis=1)
        if outer.any():
            found.append((size, F[outer], O[outer]))
    if len(found) != 1:
        raise ValueError("contact needs one face kind on the outer surface, found "
                         f"{[s for s, _, _ in found]}")
    size, F, O = found[0]
    kind = _KIND_OF_SIZE[size]
    c0 = 1.0 / 3.0 if kind == TRI6 else 0.0
    N, dN, _ = _shape(kind, c0, c0, 0.0)
    X = nodes[F]
    n = np.cross(np.einsum("a,fak->fk", dN[:, 0], X), np.einsum("a,fak->fk", dN[:, 1], X))
    flip = np.einsum("fk,fk->f", n, np.einsum("a,fak->fk", N, X) - O) < 0
    F = F.copy()
    F[flip] = F[flip][:, _FLIP[size]]
    Z, W = _face_rule(kind)
    phi = np.empty((len(Z), size))
    weight = np.empty((len(F), len(Z)))
    X = nodes[F]
    for q, (a, b) in enumerate(Z):
        Nq, dq, _ = _shape(kind, a, b, 0.0)
        phi[q] = Nq
        t1 = np.einsum("a,fak->fk", dq[:, 0], X)
        t2 = np.einsum("a,fak->fk", dq[:, 1], X)
        weight[:, q] = W[q] * np.linalg.norm(np.cross(t1, t2), axis=1)
    open_side = np.zeros((len(F), 4), dtype=bool)
    if kind != TRI6:
        sides = [F[:, [0, 3]], F[:, [1, 2]], F[:, [0, 1]], F[:, [3, 2]]]
        keys = [tuple(k) for side in sides for k in np.sort(side, axis=1)]
        count: dict[tuple, int] = {}
        for k in keys:
            count[k] = count.get(k, 0) + 1
        open_side = np.array([count[k] == 1 for k in keys]).reshape(4, len(F)).T
    return ContactSurface(F, kind, node_arc[F].mean(axis=1), body_of[F[:, 0]], Z, phi, weight,
                          open_side)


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
        xf = x[F]
        centre = xf.mean(axis=1)
        extent = np.linalg.norm(xf - centre[:, None, :], axis=2).max(axis=1)
        pts = self.slave_points(x)
        # face pairs whose bounding spheres come within the search distance, both orders (every
        # face is slave and master), less the excluded same-fiber neighbours; then every slave
        # point of the slave face is a candidate for the master face
        nq = s.weight.shape[1]
        pairs = cKDTree(centre).query_pairs(2.0 * extent.max() + self.search, output_type="ndarray")
        pairs = np.vstack([pairs, pairs[:, ::-1]]) if len(pairs) else np.zeros((0, 2), dtype=np.int64)
        a, b = pairs[:, 0], pairs[:, 1]
        within = np.linalg.norm(centre[a] - centre[b], axis=1) <= extent[a] + extent[b] + self.search
        keep = within & ((s.body[a] != s.body[b]) | (np.abs(s.arc[a] - s.arc[b]) > self.exclusion))
        pairs = pairs[keep]
        cand_pt = (pairs[:, 0][:, None] * nq + np.arange(nq)).ravel()
        cand_face = np.repeat(pairs[:, 1], nq)
        # within reach of the master face: inside its bounding sphere, and within `search` of its
        # mean plane (plus the face's own bulge out of that plane)
        if s.kind != TRI6:
            nc = np.cross(xf[:, 2] - xf[:, 0], xf[:, 3] - xf[:, 1])
        else:
            nc = np.cross(xf[:, 1] - xf[:, 0], xf[:, 2] - xf[:, 0])
        nc /= np.linalg.norm(nc, axis=1)[:, None]
        bulge = np.abs(np.einsum("fak,fk->fa", xf - centre[:, None, :], nc)).max(axis=1)
        rel = pts[cand_pt] - centre[cand_face]
        close = ((np.linalg.norm(rel, axis=1) <= extent[cand_face] + self.search)
                 & (np.abs(np.einsum("ck,ck->c", rel, nc[cand_face])) <= bulge[cand_face] + self.search))
        cand_pt, cand_face = cand_pt[close], cand_face[close]
        gap = np.full(len(pts), np.inf)
        pass_p = np.zeros(len(pts))
        empty = np.zeros(0, dtype=np.int64)
        nd = 6 * F.shape[1]
        if len(cand_pt) == 0:
            return ContactResult(empty, empty, np.zeros((0, nd)), np.zeros((0, nd, nd)) if want_tangent
                                 else None, 0.0, gap, np.zeros((0, 2), dtype=np.int64), pass_p, empty)
        g, xi, eta, inside = project_candidates(x, F, s.phi, self.pt_face, self.pt_q, F, s.kind,
                                                cand_pt, cand_face)
        dist = np.abs(g)
        if s.kind != TRI6:
            # every face whose blending weight is nonzero there, less those (the far side of a
            # fiber) more than the search distance beyond the nearest of them
            dist[np.maximum(np.abs(xi), np.abs(eta)) >= 1.0 + BLEND] = np.inf
            near = np.full(len(pts), np.inf)
            np.minimum.at(near, cand_pt, dist)
            use = np.flatnonzero(np.isfinite(dist) & (dist <= near[cand_pt] + self.search))
            beta = BLEND
            # a point's gap: the weighted mean over its faces (continuous as they blend); none
            # where their weights sum to less than 1/2 (on a regular grid of faces they sum to 1:
            # the point lies beyond the end of the master fiber, its gap to the faces' extension
            # is not a penetration, and its force fades out)
            om = blend_weights(xi[use], eta[use], beta, s.open_side[cand_face[use]])
            sw, swg = np.zeros(len(pts)), np.zeros(len(pts))
            np.add.at(sw, cand_pt[use], om)
            np.add.at(swg, cand_pt[use], om * g[use])
            has = sw >= 0.5
            gap[has] = swg[has] / sw[has]
        else:
            # the closest master point that lies on its face; a projection just outside a face
            # (within INSIDE_TOL) counts only where no face holds one: choosing it over a
            # neighbour's point on the face would make the gap jump as it crosses the tolerance
            dist[~inside] = np.inf
            outside = ~((xi >= 0.0) & (eta >= 0.0) & (xi + eta <= 1.0))
            order = np.lexsort((dist, outside, cand_pt))
            first = np.ones(len(order), dtype=bool)
            first[1:] = cand_pt[order][1:] != cand_pt[order][:-1]
            best = order[first]
            best = use = best[np.isfinite(dist[best])]
            beta = 0.0
            gap[cand_pt[best]] = g[best]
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
