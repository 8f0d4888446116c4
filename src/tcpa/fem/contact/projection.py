"""Closest-point projection of slave points onto master faces (docs/model.md, "Contact between
turns": Search).

For a slave point x_s and a master face x_m(ξ), Newton's method on the face's quadratic map finds
the closest point ξ* ((x_s - x_m(ξ*)) · x_m,i = 0), and the signed gap is
g = (x_s - x_m(ξ*)) · n(ξ*), n the master's outward unit normal. The kernels run in the
coordinates' scalar type (float in the solver; complex works too, the Newton iterations then
converging a complex-step derivative).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..elements import face_shape_into

__all__ = ["INSIDE_TOL", "project_candidates"]

# a projection counts as on a face up to this far outside it (in ξ): at the convex edges between
# faces no slave point falls through the gap between the faces' normal cones
INSIDE_TOL = 0.05


@njit(cache=True)
def _inside(kind, xi, eta, tol):
    if kind != 1:
        return abs(xi) <= 1 + tol and abs(eta) <= 1 + tol
    return xi >= -tol and eta >= -tol and xi + eta <= 1 + tol


@njit(cache=True)
def _face_map_into(kind, xi, eta, nodes, N, dN, ddN, out):
    """The face map of a face with nodes (n, 3) at (ξ, η) into out (6, 3): the point x, its
    tangents x,ξ x,η and second derivatives x,ξξ x,ξη x,ηη; N, dN, ddN: work arrays
    (face_shape_into)."""
    face_shape_into(kind, xi, eta, N, dN, ddN)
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
def _closest(s0, s1, s2, xm_nodes, kind_m, xi, eta, N, dN, ddN, out, mapped):
    """Newton's iterations for the closest point of (s0, s1, s2) on the master face from (ξ, η),
    with work arrays N, dN, ddN, out (see _face_map_into); mapped: out holds the face map at the
    start already. Returns (ξ*, η*, off): off where the iterations stopped because the point
    belongs to another face (far off, or still well outside after 3 steps)."""
    for it in range(40):
        if it > 0 or not mapped:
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
        if abs(xi.real) > 3.0 or abs(eta.real) > 3.0 or (it >= 2 and not _inside(kind_m, xi.real, eta.real, 0.5)):
            return xi, eta, True
    return xi, eta, False


@njit(cache=True)
def _gap_at(s0, s1, s2, xm_nodes, kind_m, xi, eta, N, dN, ddN, out):
    """(g, n0, n1, n2): the signed gap of (s0, s1, s2) at the master face's point (ξ, η) and the
    unit normal there, the face map left in out."""
    _face_map_into(kind_m, xi, eta, xm_nodes, N, dN, ddN, out)
    n0 = out[1, 1] * out[2, 2] - out[1, 2] * out[2, 1]
    n1 = out[1, 2] * out[2, 0] - out[1, 0] * out[2, 2]
    n2 = out[1, 0] * out[2, 1] - out[1, 1] * out[2, 0]
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    g = (s0 - out[0, 0]) * n0 + (s1 - out[0, 1]) * n1 + (s2 - out[0, 2]) * n2
    return g, n0, n1, n2


@njit(cache=True)
def _slave_point(xs_nodes, phi_s):
    z = 0.0 * xs_nodes[0, 0]
    s0, s1, s2 = z, z, z
    for a in range(xs_nodes.shape[0]):
        s0 += phi_s[a] * xs_nodes[a, 0]
        s1 += phi_s[a] * xs_nodes[a, 1]
        s2 += phi_s[a] * xs_nodes[a, 2]
    return s0, s1, s2


@njit(cache=True)
def _gap_ws(xs_nodes, phi_s, xm_nodes, kind_m, xi0, eta0, N, dN, ddN, out):
    """Closest point of the slave point Σ φ_s x_s on the master face, and the gap there, with
    work arrays N, dN, ddN, out (see _face_map_into) of the coordinates' scalar type; on return
    they hold the face map at ξ*. Returns (g, ξ*, η*, n0, n1, n2), n the unit normal."""
    s0, s1, s2 = _slave_point(xs_nodes, phi_s)
    z = 0.0 * s0
    xi, eta, _ = _closest(s0, s1, s2, xm_nodes, kind_m, xi0 + z, eta0 + z, N, dN, ddN, out, False)
    g, n0, n1, n2 = _gap_at(s0, s1, s2, xm_nodes, kind_m, xi, eta, N, dN, ddN, out)
    return g, xi, eta, n0, n1, n2


@njit(cache=True)
def _gather(x, faces, f, out):
    """out[a] = x[faces[f, a]]: face f's nodal positions into out (nfn, 3)."""
    for a in range(faces.shape[1]):
        n = faces[f, a]
        for k in range(3):
            out[a, k] = x[n, k]


@njit(parallel=True, cache=True)
def _centre_maps(x, mfaces, kind_m, x0):
    """(nf, 6, 3): each master face's map at its centre (ξ = η = x0), where every projection
    starts."""
    nf, nm = mfaces.shape
    maps = np.empty((nf, 6, 3), x.dtype)
    for f in prange(nf):
        N, dN, ddN = np.zeros(nm), np.zeros((nm, 2)), np.zeros((nm, 3))
        xm_nodes = np.empty((nm, 3), x.dtype)
        _gather(x, mfaces, f, xm_nodes)
        _face_map_into(kind_m, x0, x0, xm_nodes, N, dN, ddN, maps[f])
    return maps


@njit(parallel=True, cache=True)
def project_candidates(x, sfaces, phi, pt_face, pt_q, mfaces, kind_m, cand_pt, cand_face):
    """Gap, ξ*, η* and whether ξ* lies on the face (within INSIDE_TOL), for each (slave point,
    master face) candidate. Where the iterations leave for another face (ξ* more than 0.5
    outside it, far from any blend zone), the gap is +inf and the point not inside. Where
    there are more candidates than master faces, each face's map at its centre is computed
    once, not per candidate (the same values)."""
    nc = len(cand_pt)
    g = np.empty(nc)
    xi = np.empty(nc)
    eta = np.empty(nc)
    inside = np.empty(nc, dtype=np.bool_)
    x0 = 1.0 / 3.0 if kind_m == 1 else 0.0
    nm, ns = mfaces.shape[1], sfaces.shape[1]
    shared = nc > mfaces.shape[0]
    maps = _centre_maps(x, mfaces, kind_m, x0) if shared else np.empty((0, 6, 3), x.dtype)
    chunks = max(1, min(nc, 64))
    for t in prange(chunks):  # work arrays once per chunk, not per projection
        N, dN, ddN, out = np.zeros(nm), np.zeros((nm, 2)), np.zeros((nm, 3)), np.zeros((6, 3), x.dtype)
        xs_nodes, xm_nodes = np.empty((ns, 3), x.dtype), np.empty((nm, 3), x.dtype)
        for c in range(t * nc // chunks, (t + 1) * nc // chunks):
            p = cand_pt[c]
            f = cand_face[c]
            _gather(x, sfaces, pt_face[p], xs_nodes)  # copied into the chunk's arrays: an
            _gather(x, mfaces, f, xm_nodes)  # x[faces[f]] per candidate allocates
            s0, s1, s2 = _slave_point(xs_nodes, phi[pt_q[p]])
            if shared:
                out[:, :] = maps[f]
            a, b, off = _closest(s0, s1, s2, xm_nodes, kind_m, x0, x0, N, dN, ddN, out, shared)
            xi[c], eta[c] = a, b
            if off:
                g[c], inside[c] = np.inf, False
            else:
                g[c] = _gap_at(s0, s1, s2, xm_nodes, kind_m, a, b, N, dN, ddN, out)[0]
                inside[c] = _inside(kind_m, a, b, INSIDE_TOL)
    return g, xi, eta, inside
