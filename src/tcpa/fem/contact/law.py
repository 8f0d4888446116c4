"""The smoothed penalty law and the blending weights of quadrilateral faces (docs/model.md,
"Contact between turns": Law, Blended faces).

One pass's pressure is p(g) = -ε_N g for g <= -δ, ε_N (δ - g)² / (4δ) for |g| < δ and 0 for
g >= δ (ε_N: penalty, N/mm³; δ: smoothing, mm): the plain penalty law with its kink at g = 0
rounded over ±δ, so that the residual is C¹ and Newton does not chatter on points that touch with
next to no force. Its energy density is Φ(g), Φ' = -p.

A pair's energy is weighted by ω(ξ*, η*) = S(ξ*) S(η*), S the quintic smoothstep from 1 at
|ξ| <= 1 - β to 0 at |ξ| >= 1 + β with S(1 - t) + S(1 + t) = 1: on a regular grid of faces the
weights of a point's faces sum to one, and the blended energy is C² across edges and corners.

Both are numba-compiled and take float or complex arguments (the branch follows the real part);
blend_curvature, S'', is float only (the pair tangent's blend terms).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["penalty_law", "blend_weight", "blend_curvature", "blend_weights"]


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
def _blend_zone(t, beta, lo_open, hi_open):
    """(sg, start, width) of the smoothstep's zone on t's side of the face (t: float): it runs
    from |t| = start over width, towards an open side from the edge itself."""
    sg = 1.0 if t >= 0.0 else -1.0
    open_ = hi_open if sg > 0.0 else lo_open
    start, width = (1.0, beta) if open_ else (1.0 - beta, 2.0 * beta)
    return sg, start, width


@njit(cache=True)
def blend_weight(t, beta, lo_open, hi_open):
    """(S, dS/dt): the quintic smoothstep in a face coordinate t (float or complex), 1 for
    |t| <= 1 - β, 0 for |t| >= 1 + β, with S(1 - u) + S(1 + u) = 1 about the edge; towards an
    open side (lo_open: t = -1, hi_open: t = 1; no neighbouring face) 1 up to the edge and 0 from
    1 + β on."""
    sg, start, width = _blend_zone(t.real, beta, lo_open, hi_open)
    a = abs(t.real)
    if a <= start:
        return 1.0 + 0.0 * t, 0.0 * t
    if a >= 1.0 + beta:
        return 0.0 * t, 0.0 * t
    u = (start + width - sg * t) / width
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u), \
        -sg / width * 30.0 * u * u * (1.0 - u) * (1.0 - u)


@njit(cache=True)
def blend_curvature(t, beta, lo_open, hi_open):
    """d²S/dt² of blend_weight's smoothstep at the face coordinate t (float)."""
    sg, start, width = _blend_zone(t, beta, lo_open, hi_open)
    a = abs(t)
    if a <= start or a >= 1.0 + beta:
        return 0.0
    u = (start + width - sg * t) / width
    return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (width * width)


@njit(cache=True)
def blend_weights(xi, eta, beta, open_side):
    """ω = S(ξ) S(η) (blend_weight) for arrays of face coordinates; open_side (n, 4) per entry."""
    om = np.empty(len(xi))
    for c in range(len(xi)):
        o = open_side[c]
        om[c] = blend_weight(xi[c], beta, o[0], o[1])[0] * blend_weight(eta[c], beta, o[2], o[3])[0]
    return om
