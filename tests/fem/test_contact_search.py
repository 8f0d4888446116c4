"""The candidate list kept between contact evaluations gives exactly a fresh search's candidates."""

from __future__ import annotations

import numpy as np
import pytest

from tcpa.fem.contact import Contact, outer_surface
from tcpa.fem.contact.search import candidates
from tcpa.fem.contact.surface import end_caps
from tcpa.fem.elements import TRI6
from tcpa.geometry import Helix
from tcpa.mesh import tet_mesh

from .test_contact import _t_junction, two_fibers


def _fresh(c: Contact, x: np.ndarray):
    caps = c.caps
    return candidates(c.surface, x, c.slave_points(x), c.exclusion, c.search,
                      None if caps is None else caps.arc, None if caps is None else caps.body)


def _walk(c: Contact, x0: np.ndarray, rng, motions):
    """The list's and a fresh search's candidates at states x0 + δ, each node's |δ| one of
    motions (mm) in a random direction; returns the number of states where they differ."""
    differ = 0
    for m in motions:
        d = rng.normal(size=x0.shape)
        d *= m / np.linalg.norm(d, axis=1)[:, None]
        x = x0 + d
        listed = c._candidates(x, c.slave_points(x))
        fresh = _fresh(c, x)
        differ += not (np.array_equal(listed[0], fresh[0]) and np.array_equal(listed[1], fresh[1]))
    return differ


def test_the_kept_list_gives_a_fresh_searchs_candidates_and_is_rebuilt_once_the_faces_move():
    nodes, surf = two_fibers(1.02, around=8, layers=1)  # 20 µm apart: many candidates near the edge
    c = Contact(surf, 1e4, exclusion=1e9, search=0.05, smoothing=1e-3)
    lst = c._candidates
    assert lst.limit == 0.05 / 6  # quad8 faces: Λ = 3, so (Λ + 3) d bounds every change
    rng = np.random.default_rng(7)
    c._candidates(nodes, c.slave_points(nodes))  # built here
    assert len(lst._pt) > len(_fresh(c, nodes)[0]) > 0
    # below the limit: reused, and the same candidates every time
    assert _walk(c, nodes, rng, 0.99 * lst.limit * rng.random(40)) == 0
    assert lst.builds == 1 and lst.uses == 41
    # beyond it: built anew, still the same candidates
    assert _walk(c, nodes, rng, lst.limit * (1.5 + 20 * rng.random(10))) == 0
    assert lst.builds == 11


def test_the_kept_list_of_end_cap_points_gives_a_fresh_searchs_candidates():
    nodes, surf, caps, n1 = _t_junction(0.02)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-4, caps=caps)
    rng = np.random.default_rng(5)
    c._candidates(nodes, c.slave_points(nodes))
    first = surf.weight.size
    assert (c._candidates._pt >= first).any()  # cap points among the candidates
    assert _walk(c, nodes, rng, 0.99 * c._candidates.limit * rng.random(30)) == 0
    assert c._candidates.builds == 1


def test_the_kept_list_of_a_tet_meshs_tri6_faces_gives_a_fresh_searchs_candidates():
    h = Helix(1.68, 1.03, 1, 2)  # one turn, 30 µm between the turns' surfaces
    m = tet_mesh(h, 0.5, 2, 0.0, 8, 1, 8)
    ends = np.concatenate([m.node_groups["top"], m.node_groups["bottom"]])
    arc = m.node_param * h.speed
    surf = outer_surface(m.nodes, m.blocks, ends, arc)
    assert surf.kind == TRI6
    caps = end_caps(m.nodes, m.blocks, ends, arc, surf.faces.shape[1])
    c = Contact(surf, 1e4, exclusion=3.0, search=0.1, smoothing=1e-3, caps=caps)
    c._candidates(m.nodes, c.slave_points(m.nodes))
    assert len(c._candidates._pt) > len(_fresh(c, m.nodes)[0]) > 0
    rng = np.random.default_rng(0)
    assert _walk(c, m.nodes, rng, 0.99 * c._candidates.limit * rng.random(20)) == 0
    assert c._candidates.builds == 1


def test_a_list_kept_through_ten_times_the_motion_would_miss_candidates():
    # the checks above can fail: kept while the faces move by up to ten times the limit, the list
    # gives other candidates than a fresh search
    nodes, surf = two_fibers(1.02, around=8, layers=1)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.05, smoothing=1e-3)
    c._candidates(nodes, c.slave_points(nodes))
    limit = c._candidates.limit
    c._candidates.limit = 10 * limit
    rng = np.random.default_rng(7)
    assert _walk(c, nodes, rng, 9.9 * limit * np.ones(20)) > 0
    assert c._candidates.builds == 1


def test_non_finite_positions_are_searched_afresh_and_refused():
    nodes, surf = two_fibers(1.02, around=8, layers=1)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.05, smoothing=1e-3)
    c._candidates(nodes, c.slave_points(nodes))
    x = nodes.copy()
    x[surf.faces[0, 0]] = np.nan
    with pytest.raises(ValueError):
        c._candidates(x, c.slave_points(x))
