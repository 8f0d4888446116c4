"""Which projected candidates carry a slave point, per face kind (docs/model.md, "Contact between
turns": Blended faces).

Quad8 and quad9 surfaces (the swept mesh) are blended across face edges. Neighbouring faces meet
at a small kink, so where a slave point's closest point crosses from one face to the next the gap
is continuous but its gradient (the normal) is not, and at a dented (concave) edge not even the
gap: with one face per point the force jumps there, and Newton cycled on closed coils. So a slave
point pairs with every candidate face whose projection lies within BLEND of it (in ξ) and whose
gap is within the search distance of the nearest one, each pair weighted by ω
(tcpa.fem.contact.law.blend_weights). Where faces meet at an angle θ the blended gap differs from
the nearest face's by about |g| θ, within BLEND of the edge.

Tri6 surfaces (tet meshes) are not blended: a slave point takes the closest master point whose ξ*
lies on a face; only where none does, one within INSIDE_TOL outside a face (the convex edges
between faces).
"""

from __future__ import annotations

import numpy as np

from .law import blend_weights

__all__ = ["BLEND", "blended_faces", "nearest_face"]

# quadrilateral faces blend over ±BLEND (in ξ) about their edges
BLEND = 0.2


def blended_faces(g, xi, eta, cand_pt, cand_face, open_side, n_points, search):
    """(use, gap, β) for quad8/9 faces: the candidates that carry their points, each point's gap
    (n_points,) mm, the blend-weighted mean of its faces' (+inf where none), and the blend width.

    g, xi, eta: the candidates' projections (tcpa.fem.contact.projection.project_candidates);
    open_side: the surface's (nf, 4); search: mm."""
    gap = np.full(n_points, np.inf)
    dist = np.abs(g)
    # every face whose blending weight is nonzero there, less those (the far side of a fiber) more
    # than the search distance beyond the nearest of them
    dist[np.maximum(np.abs(xi), np.abs(eta)) >= 1.0 + BLEND] = np.inf
    near = np.full(n_points, np.inf)
    np.minimum.at(near, cand_pt, dist)
    use = np.flatnonzero(np.isfinite(dist) & (dist <= near[cand_pt] + search))
    beta = BLEND
    # a point's gap: the weighted mean over its faces (continuous as they blend); none where their
    # weights sum to less than 1/2 (on a regular grid of faces they sum to 1: the point lies
    # beyond the end of the master fiber, its gap to the faces' extension is not a penetration,
    # and its force fades out)
    om = blend_weights(xi[use], eta[use], beta, open_side[cand_face[use]])
    sw, swg = np.zeros(n_points), np.zeros(n_points)
    np.add.at(sw, cand_pt[use], om)
    np.add.at(swg, cand_pt[use], om * g[use])
    has = sw >= 0.5
    gap[has] = swg[has] / sw[has]
    return use, gap, beta


def nearest_face(g, xi, eta, inside, cand_pt, n_points):
    """(use, gap, β = 0) for tri6 faces: per slave point the one candidate that carries it and its
    gap (n_points,) mm (+inf where none); inside: the projection lies within INSIDE_TOL of its
    face."""
    gap = np.full(n_points, np.inf)
    dist = np.abs(g)
    # the closest master point that lies on its face; a projection just outside a face (within
    # INSIDE_TOL) counts only where no face holds one: choosing it over a neighbour's point on
    # the face would make the gap jump as it crosses the tolerance
    dist[~inside] = np.inf
    outside = ~((xi >= 0.0) & (eta >= 0.0) & (xi + eta <= 1.0))
    order = np.lexsort((dist, outside, cand_pt))
    first = np.ones(len(order), dtype=bool)
    first[1:] = cand_pt[order][1:] != cand_pt[order][:-1]
    best = order[first]
    best = best[np.isfinite(dist[best])]
    gap[cand_pt[best]] = g[best]
    return best, gap, 0.0
