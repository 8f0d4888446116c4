"""Quadratic solid elements: 20-node (serendipity) and 27-node (triquadratic) hexahedra, 15- and
18-node wedges, 10-node tetrahedron (VTK node order; for the 20/15/10-node ones also Abaqus's).
The 27- and 18-node elements add the face-centre nodes of the quadrilateral faces (VTK order:
the hexahedron's faces x = -1, x = 1, y = -1, y = 1, z = -1, z = 1, then its centre; the wedge's
faces (0,1,4,3), (1,2,5,4), (2,0,3,5)).

Shape functions are the nodal (Lagrange-interpolating) basis of each element's serendipity
polynomial space, obtained by inverting the Vandermonde matrix at the nodes; quadrature rules are
Gauss (line, hexahedron) and Strang–Fix / Dunavant (triangle) products.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["ElementType", "element_type", "reference_nodes"]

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
# per kind: corners, edges (mid-edge nodes), further nodes (face and body centres), monomials
_SPACES = {"hexahedron20": (_HEX_CORNERS, _HEX_EDGES, [], _HEX20_MONOMIALS),
           "hexahedron27": (_HEX_CORNERS, _HEX_EDGES, _HEX_FACE_CENTRES, _HEX27_MONOMIALS),
           "wedge15": (_WEDGE_CORNERS, _WEDGE_EDGES, [], _WEDGE15_MONOMIALS),
           "wedge18": (_WEDGE_CORNERS, _WEDGE_EDGES, _WEDGE_FACE_CENTRES, _WEDGE18_MONOMIALS),
           "tetra10": (_TET_CORNERS, _TET_EDGES, [], _TET10_MONOMIALS)}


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


@dataclass(frozen=True)
class ElementType:
    kind: str
    n_nodes: int
    coefficients: np.ndarray  #: (n_monomials, n_nodes): N_a(x) = Σ_m coeff[m, a] x^m
    monomials: tuple

    def shape(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """N (nq, n_nodes) and dN/dξ (nq, n_nodes, 3) at reference points pts (nq, 3)."""
        pts = np.atleast_2d(pts)
        e = np.array(self.monomials)  # (nm, 3)
        V = np.prod(pts[:, None, :] ** e[None], axis=2)  # (nq, nm)
        dV = np.empty(pts.shape[:1] + e.shape)
        for d in range(3):
            ed = e.copy()
            fac = ed[:, d].astype(float)
            ed[:, d] = np.maximum(ed[:, d] - 1, 0)
            dV[:, :, d] = fac * np.prod(pts[:, None, :] ** ed[None], axis=2)
        return V @ self.coefficients, np.einsum("qmd,ma->qad", dV, self.coefficients)


@lru_cache(maxsize=None)
def element_type(kind: str) -> ElementType:
    monos = _SPACES[kind][3]
    nodes = reference_nodes(kind)
    e = np.array(monos)
    V = np.prod(nodes[:, None, :] ** e[None], axis=2)  # (n_nodes, nm): V[a, m] = x_a^m
    coeff = np.linalg.inv(V)  # N_a(x_b) = δ_ab
    return ElementType(kind, len(nodes), coeff, tuple(monos))
