"""Quadratic solid elements: 20-node (serendipity) and 27-node (triquadratic) hexahedra, 15- and
18-node wedges, 10-node tetrahedron (VTK node order; for the 20/15/10-node ones also Abaqus's).
The 27- and 18-node elements add the face-centre nodes of the quadrilateral faces (VTK order:
the hexahedron's faces x = -1, x = 1, y = -1, y = 1, z = -1, z = 1, then its centre; the wedge's
faces (0,1,4,3), (1,2,5,4), (2,0,3,5)).

Shape functions are the nodal (Lagrange-interpolating) basis of each element's serendipity
polynomial space, obtained by inverting the Vandermonde matrix at the nodes; quadrature rules are
Gauss (line, hexahedron) and Strang–Fix / Dunavant (triangle) products.

The elements' faces (quad8, quad9, tri6; reference coordinates (ξ, η) in [-1, 1]² or the unit
triangle) are element types of the same construction (`element_type("quad8")`). The contact
kernels evaluate them, with second derivatives, in numba-compiled closed form (`face_shape`,
`face_shape_into`; docs/model.md, "Contact between turns"), factored by hand rather than summed
from the Vandermonde coefficients: the monomial sum rounds differently (by up to 1e-15), which
would move the contact results in their last digits. The tests hold the two equal to 1e-13.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

__all__ = ["ElementType", "element_type", "reference_nodes", "QUAD8", "TRI6", "QUAD9", "FACE_KINDS",
           "face_quadrature", "face_shape", "face_shape_into", "face_third_into"]

# the contact surface's face kinds (integers: numba kernels branch on them) and their element types
QUAD8, TRI6, QUAD9 = 0, 1, 2
FACE_KINDS = {QUAD8: "quad8", TRI6: "tri6", QUAD9: "quad9"}

_HEX_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                         [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
_HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
              (0, 4), (1, 5), (2, 6), (3, 7)]
_WEDGE_CORNERS = np.array([[0, 0, -1], [1, 0, -1], [0, 1, -1],
                           [0, 0, 1], [1, 0, 1], [0, 1, 1]], dtype=float)
_WEDGE_EDGES = [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (0, 3), (1, 4), (2, 5)]
_TET_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
_TET_EDGES = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]

# exponents (i, j, k) of x^i y^j z^k spanning each element's space
_HEX20_MONOMIALS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (2, 0, 0), (0, 2, 0), (0, 0, 2),
                    (1, 1, 0), (0, 1, 1), (1, 0, 1), (2, 1, 0), (2, 0, 1), (1, 2, 0), (0, 2, 1),
                    (1, 0, 2), (0, 1, 2), (1, 1, 1), (2, 1, 1), (1, 2, 1), (1, 1, 2)]
_WEDGE15_MONOMIALS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (2, 0, 0), (1, 1, 0), (0, 2, 0),
                      (1, 0, 1), (0, 1, 1), (0, 0, 2), (2, 0, 1), (1, 1, 1), (0, 2, 1), (1, 0, 2),
                      (0, 1, 2)]


_HEX27_MONOMIALS = [(i, j, k) for k in range(3) for j in range(3) for i in range(3)]
_WEDGE18_MONOMIALS = [(i, j, k) for k in range(3) for j in range(3) for i in range(3 - j)]
_HEX_FACE_CENTRES = [(-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1), (0, 0, 0)]
_WEDGE_FACE_CENTRES = [(0.5, 0, 0), (0.5, 0.5, 0), (0, 0.5, 0)]
_TET10_MONOMIALS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (2, 0, 0), (0, 2, 0), (0, 0, 2),
                    (1, 1, 0), (0, 1, 1), (1, 0, 1)]
_QUAD_CORNERS = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
_QUAD_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0)]
_TRI_CORNERS = np.array([[0, 0], [1, 0], [0, 1]], dtype=float)
_TRI_EDGES = [(0, 1), (1, 2), (2, 0)]
_QUAD8_MONOMIALS = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (2, 1), (1, 2)]
_QUAD9_MONOMIALS = [(i, j) for j in range(3) for i in range(3)]
_TRI6_MONOMIALS = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
# per kind: corners, edges (mid-edge nodes), further nodes (face and body centres), monomials
_SPACES = {"hexahedron20": (_HEX_CORNERS, _HEX_EDGES, [], _HEX20_MONOMIALS),
           "hexahedron27": (_HEX_CORNERS, _HEX_EDGES, _HEX_FACE_CENTRES, _HEX27_MONOMIALS),
           "wedge15": (_WEDGE_CORNERS, _WEDGE_EDGES, [], _WEDGE15_MONOMIALS),
           "wedge18": (_WEDGE_CORNERS, _WEDGE_EDGES, _WEDGE_FACE_CENTRES, _WEDGE18_MONOMIALS),
           "tetra10": (_TET_CORNERS, _TET_EDGES, [], _TET10_MONOMIALS),
           "quad8": (_QUAD_CORNERS, _QUAD_EDGES, [], _QUAD8_MONOMIALS),
           "quad9": (_QUAD_CORNERS, _QUAD_EDGES, [(0, 0)], _QUAD9_MONOMIALS),
           "tri6": (_TRI_CORNERS, _TRI_EDGES, [], _TRI6_MONOMIALS)}


def reference_nodes(kind: str) -> np.ndarray:
    corners, edges, centres, _ = _SPACES[kind]
    mids = np.array([0.5 * (corners[a] + corners[b]) for a, b in edges])
    return np.vstack([corners, mids] + ([np.array(centres, dtype=float)] if centres else []))


def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.legendre.leggauss(n)


def _triangle_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (r, s) and weights on the unit triangle (area 1/2); n = 3 (degree 2) or 6 (degree 4)."""
    if n == 3:
        pts = np.array([[1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])
        return pts, np.full(3, 1 / 6)
    a, b = 0.445948490915965, 0.091576213509771
    wa, wb = 0.223381589678011 / 2, 0.109951743655322 / 2
    pts = np.array([[a, a], [1 - 2 * a, a], [a, 1 - 2 * a], [b, b], [1 - 2 * b, b], [b, 1 - 2 * b]])
    return pts, np.array([wa] * 3 + [wb] * 3)


def quadrature(kind: str, integration: str) -> tuple[np.ndarray, np.ndarray]:
    """Points (nq, 3) and weights (nq,) in reference coordinates."""
    if kind == "tetra10":  # 4-point degree-2 rule (Abaqus C3D10's), volume 1/6, for both
        a, b = 0.5854101966249685, 0.1381966011250105
        P = np.array([[b, b, b], [a, b, b], [b, a, b], [b, b, a]])
        return P, np.full(4, 1.0 / 24.0)
    if kind in ("hexahedron20", "hexahedron27"):
        n = 3 if integration == "full" else 2
        x, w = _gauss(n)
        P = np.array([[a, b, c] for c in x for b in x for a in x])
        W = np.array([wa * wb * wc for wc in w for wb in w for wa in w])
        return P, W
    # the wedge keeps the 6-point triangle rule in both: 3 points × 2 would leave zero-energy
    # modes (6 points · 6 strains < 39 deformation modes) that can spread through the centre ring
    tri_pts, tri_w = _triangle_rule(6)
    z, wz = _gauss(3 if integration == "full" else 2)
    P = np.array([[r, s, c] for c in z for r, s in tri_pts])
    W = np.array([wt * wc for wc in wz for wt in tri_w])
    return P, W


def face_quadrature(face_kind: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (nq, 2) and weights (nq,) on a reference face: 3x3 Gauss on QUAD8 and QUAD9, the
    6-point degree-4 triangle rule on TRI6."""
    if face_kind == TRI6:
        return _triangle_rule(6)
    g, w = _gauss(3)
    return np.array([(a, b) for b in g for a in g]), np.array([wa * wb for wb in w for wa in w])


@dataclass(frozen=True)
class ElementType:
    kind: str
    n_nodes: int
    coefficients: np.ndarray  #: (n_monomials, n_nodes): N_a(x) = Σ_m coeff[m, a] x^m
    monomials: tuple

    def shape(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """N (nq, n_nodes) and dN/dξ (nq, n_nodes, dim) at reference points pts (nq, dim)."""
        pts = np.atleast_2d(pts)
        e = np.array(self.monomials)  # (nm, dim)
        V = np.prod(pts[:, None, :] ** e[None], axis=2)  # (nq, nm)
        dV = np.empty(pts.shape[:1] + e.shape)
        for d in range(e.shape[1]):
            ed = e.copy()
            fac = ed[:, d].astype(float)
            ed[:, d] = np.maximum(ed[:, d] - 1, 0)
            dV[:, :, d] = fac * np.prod(pts[:, None, :] ** ed[None], axis=2)
        return V @ self.coefficients, np.einsum("qmd,ma->qad", dV, self.coefficients)

    def second_derivatives(self, pts: np.ndarray) -> np.ndarray:
        """∂²N/∂ξ_i∂ξ_j (nq, n_nodes, dim, dim) at reference points pts (nq, dim)."""
        pts = np.atleast_2d(pts)
        e = np.array(self.monomials)
        dim = e.shape[1]
        ddV = np.empty(pts.shape[:1] + e.shape + (dim,))
        for i in range(dim):
            for j in range(dim):
                ed = e.copy()
                fac = ed[:, i].astype(float)
                ed[:, i] = np.maximum(ed[:, i] - 1, 0)
                fac = fac * ed[:, j]
                ed[:, j] = np.maximum(ed[:, j] - 1, 0)
                ddV[:, :, i, j] = fac * np.prod(pts[:, None, :] ** ed[None], axis=2)
        return np.einsum("qmij,ma->qaij", ddV, self.coefficients)


@lru_cache(maxsize=None)
def element_type(kind: str) -> ElementType:
    monos = _SPACES[kind][3]
    nodes = reference_nodes(kind)
    e = np.array(monos)
    V = np.prod(nodes[:, None, :] ** e[None], axis=2)  # (n_nodes, nm): V[a, m] = x_a^m
    coeff = np.linalg.inv(V)  # N_a(x_b) = δ_ab
    return ElementType(kind, len(nodes), coeff, tuple(monos))


@njit(cache=True)
def face_shape(kind, xi, eta, z):
    """Face shape functions N (n,), ∂N/∂(ξ,η) (n, 2) and second derivatives (n, 3: ξξ, ξη, ηη)
    of a QUAD8, QUAD9 or TRI6 face at (ξ, η); z: a zero of the working scalar type (float or
    complex)."""
    n = 8 if kind == 0 else (9 if kind == 2 else 6)
    N, d, dd = np.zeros(n) + z, np.zeros((n, 2)) + z, np.zeros((n, 3)) + z
    face_shape_into(kind, xi, eta, N, d, dd)
    return N, d, dd


@njit(cache=True)
def face_shape_into(kind, xi, eta, N, d, dd):
    """face_shape into given arrays (of the working scalar type), every entry written; the
    element types "quad8", "quad9" and "tri6" in closed form (node order as theirs)."""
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
def face_third_into(kind, xi, eta, ddd):
    """Third derivatives of the face shape functions at (ξ, η) into ddd (n, 4: ξξξ, ξξη, ξηη,
    ηηη), every entry written; the element types of face_shape_into (tri6 is quadratic: zero)."""
    ddd[:, :] = 0.0
    if kind == 0:
        cs = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))
        for i in range(4):
            a, b = cs[i]
            ddd[i, 1], ddd[i, 2] = 0.5 * b, 0.5 * a
        ddd[4, 1], ddd[5, 2], ddd[6, 1], ddd[7, 2] = 1.0, -1.0, -1.0, 1.0
    elif kind == 2:
        dx = (xi - 0.5, -2 * xi, xi + 0.5)
        dy = (eta - 0.5, -2 * eta, eta + 0.5)
        ddq = (1.0, -2.0, 1.0)
        ij = ((0, 0), (2, 0), (2, 2), (0, 2), (1, 0), (2, 1), (1, 2), (0, 1), (1, 1))
        for a in range(9):
            i, j = ij[a]
            ddd[a, 1], ddd[a, 2] = ddq[i] * dy[j], dx[i] * ddq[j]
