"""The candidate list kept between contact evaluations gives exactly a fresh search's candidates."""

from __future__ import annotations

import numpy as np

from tcpa.fem.contact import Contact
from tcpa.fem.contact.search import candidates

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


def test_without_the_motion_rule_the_kept_list_would_miss_candidates():
    # the check above can fail: a list kept through larger motions gives other candidates
    nodes, surf = two_fibers(1.02, around=8, layers=1)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.05, smoothing=1e-3)
    c._candidates(nodes, c.slave_points(nodes))
    c._candidates.limit = np.inf
    rng = np.random.default_rng(7)
    assert _walk(c, nodes, rng, np.full(10, 0.1)) > 0
