"""Self-contact: the outer surface, gaps of known geometry, the smoothed penalty law, and the
contact forces and tangent against finite differences of the energy and forces."""

import math

import numpy as np
import pytest

from tcpa.fem.contact import Contact, outer_surface
from tcpa.fem.contact.law import penalty_law
from tcpa.fem.elements import FACE_KINDS, QUAD8, QUAD9, TRI6, element_type, face_shape
from tcpa.geometry import Straight
from tcpa.mesh import ElementBlock, swept_mesh


def two_fibers(offset_x, radius=0.5, length=1.0, around=16, layers=2, element="hex20"):
    m = swept_mesh(Straight(length), radius, 2, 0.0, around, 1, layers, element)
    n1 = len(m.nodes)
    nodes = np.vstack([m.nodes, m.nodes + [offset_x, 0.0, 0.0]])
    blocks = [ElementBlock(b.kind, b.connectivity + k * n1, b.annulus, b.core)
              for k in (0, 1) for b in m.blocks]
    ends = np.concatenate([m.node_groups["top"], m.node_groups["bottom"]])
    surf = outer_surface(nodes, blocks, np.concatenate([ends, ends + n1]),
                         np.concatenate([m.node_param] * 2), np.repeat([0, 1], n1))
    return nodes, surf


@pytest.mark.parametrize("element,face_nodes", [("hex20", 8), ("hex27", 9)])
def test_outer_surface_area_and_outward_normals(element, face_nodes):
    nodes, surf = two_fibers(3.0, element=element)
    assert surf.faces.shape == (2 * 16 * 2, face_nodes)
    # the quadratic faces reproduce the cylinders' lateral area closely
    assert surf.weight.sum() == pytest.approx(2 * 2 * math.pi * 0.5 * 1.0, rel=2e-4)
    # separated fibers: nothing in contact, every gap to the other fiber close to 3 - 1
    c = Contact(surf, 1e3, exclusion=1e9, search=2.5)
    r = c.evaluate(nodes, False)
    assert len(r.sf) == 0
    g = r.gap[np.isfinite(r.gap)]
    assert g.min() == pytest.approx(2.0, abs=2e-3)


@pytest.mark.parametrize("changes", [{}, {"geometry.coil_diameter": 8.0},
                                     {"model.kind": "periodic", "geometry.coil_diameter": 8.0},
                                     {"mesh.element": "hex27", "mesh.integration": "full"}],
                         ids=["validation coil", "D = 8 mm", "D = 8 mm cell", "hex27"])
def test_every_face_of_a_coarse_curved_coil_points_away_from_its_fiber(changes):
    # one element per 45° of a coil: long, curved elements whose nodes' mean lies outside the
    # thin outer annulus (it turned a quarter of the validation coil's faces inward)
    import tcpa
    from tcpa.fem.model import build_model

    m = build_model(tcpa.Config.default().replace(**changes))
    s = m.structure.contact.surface
    X = m.mesh.nodes[s.faces]
    c0 = 0.0
    N, dN, _ = face_shape(s.kind, c0, c0, 0.0)
    centre = np.einsum("a,fak->fk", N, X)
    normal = np.cross(np.einsum("a,fak->fk", dN[:, 0], X), np.einsum("a,fak->fk", dN[:, 1], X))
    t = m.mesh.node_param[s.faces].mean(axis=1)
    axis = m.centerline.point(t)
    assert (np.einsum("fk,fk->f", normal, centre - axis) > 0).all()


@pytest.mark.parametrize("element", ["hex20", "hex27"])
def test_only_the_faces_at_the_end_caps_have_open_sides(element):
    nodes, surf = two_fibers(3.0, layers=3, element=element)
    n_open = surf.open_side.sum(axis=1)
    at_end = np.isin(np.arange(len(surf.faces)), np.flatnonzero(n_open))
    assert set(n_open) == {0, 1}
    assert at_end.sum() == 2 * 2 * 16  # the first and last ring of each fiber
    assert np.allclose(np.sort(np.unique(np.round(surf.arc[at_end], 9))), [1 / 6, 5 / 6])


def test_overlap_gap_matches_geometry():
    # centres 0.98 apart: 0.02 overlap on the line joining them, less off it
    nodes, surf = two_fibers(0.98, around=32)
    c = Contact(surf, 1e3, exclusion=1e9, search=0.1)
    r = c.evaluate(nodes, False)
    assert r.gap.min() == pytest.approx(-0.02, abs=5e-4)
    assert len(r.sf) > 0


def test_penalty_law_is_c1_and_its_energy_integrates():
    eps, d = 100.0, 1e-3
    for g0 in (-d, d, 0.0):
        lo, hi = penalty_law(g0 - 1e-9, eps, d), penalty_law(g0 + 1e-9, eps, d)
        assert abs(lo[0] - hi[0]) < 1e-6 and abs(lo[1] - hi[1]) < 1e-4
    for g in (-5 * d, -0.5 * d, 0.3 * d):
        p, dp, phi = penalty_law(g, eps, d)
        h = 1e-8
        assert -(penalty_law(g + h, eps, d)[2] - penalty_law(g - h, eps, d)[2]) / (2 * h) == pytest.approx(p, rel=1e-5)
        assert (penalty_law(g + h, eps, d)[0] - penalty_law(g - h, eps, d)[0]) / (2 * h) == pytest.approx(dp, rel=1e-5)
    assert penalty_law(-1.0, eps, d)[0] == pytest.approx(100.0)
    assert penalty_law(2 * d, eps, d)[0] == 0.0


def _assembled(c, x, F, M=None, want_tangent=True):
    """(energy, global force, global tangent or None) of the contact at nodal positions x; F: the
    slave faces, M: the master faces (default F)."""
    M = F if M is None else M
    r = c.evaluate(x, want_tangent)
    f = np.zeros(x.size)
    K = np.zeros((x.size, x.size)) if want_tangent else None
    for k in range(len(r.sf)):
        dofs = (3 * np.concatenate([F[r.sf[k]], M[r.mf[k]]])[:, None] + np.arange(3)).ravel()
        np.add.at(f, dofs, r.fe[k])
        if want_tangent:
            np.add.at(K, np.ix_(dofs, dofs), r.Ke[k])  # a cap face's padding repeats a node
    return r.energy, f, K


@pytest.mark.parametrize("element", ["hex20", "hex27"])
def test_contact_forces_and_tangent_match_finite_differences(element):
    nodes, surf = two_fibers(0.985, around=8, layers=1, element=element)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-3)
    rng = np.random.default_rng(4)
    x = nodes + 2e-3 * rng.normal(size=nodes.shape)
    x[len(x) // 2:, 1] += 0.07  # B's points a fifth of a face along: some in the blend zones
    r = c.evaluate(x, False)
    assert len(np.unique(r.point)) < len(r.point)  # points that pair with two faces
    E0, f0, K0 = _assembled(c, x, surf.faces)
    assert np.abs(f0).max() > 1.0
    d = rng.normal(size=x.shape)
    h = 1e-6
    Ep, fp, _ = _assembled(c, x + h * d, surf.faces)
    Em, fm, _ = _assembled(c, x - h * d, surf.faces)
    assert (Ep - Em) / (2 * h) == pytest.approx(f0 @ d.ravel(), rel=1e-6)
    fd = (fp - fm) / (2 * h)
    assert np.linalg.norm(K0 @ d.ravel() - fd) < 1e-6 * np.linalg.norm(fd)
    assert np.allclose(K0, K0.T, atol=1e-8 * np.abs(K0).max())


def _kinked_pair():
    """Fiber B (body 1) overlapping fiber A by 0.01 mm, A's faces meeting at a clear kink (their
    mid-edge nodes pushed out 0.01 mm)."""
    nodes0, surf = two_fibers(0.99, around=8, layers=1)
    mid = np.unique(surf.faces[surf.body == 0][:, 4:])
    nodes0[mid, :2] *= (1 + 0.01 / np.linalg.norm(nodes0[mid, :2], axis=1))[:, None]
    return nodes0, surf


def test_gap_is_continuous_as_a_point_crosses_the_edge_between_master_faces():
    # Fiber B slides past fiber A tangentially (along y) in small steps, overlapping by 0.01 mm:
    # every slave point's gap must change by about the slide times a slope, never jump. A's faces
    # are made to meet at a clear kink (mid-edge nodes pushed out 0.01 mm); there a projection
    # just outside one face (accepted within INSIDE_TOL for the convex edges) must not win over
    # the neighbour's point on its face: that made the gap jump (14× the slide here, ~1e-4 mm on
    # a closed coil) and Newton cycle.
    nodes0, surf = _kinked_pair()
    n1 = len(nodes0) // 2
    c = Contact(surf, 1e3, exclusion=1e9, search=0.2)
    h = 1e-4
    prev, worst = None, 0.0
    for y in np.arange(0.0, 0.2, h):  # the faces are 0.39 mm wide around: edges are crossed
        nodes = nodes0.copy()
        nodes[n1:, 1] += y
        g = c.evaluate(nodes, False).gap
        if prev is not None:
            both = np.isfinite(g) & np.isfinite(prev) & (np.minimum(g, prev) < 0.0)
            worst = max(worst, float(np.abs(g[both] - prev[both]).max(initial=0.0)))
        prev = g
    assert worst < 5 * h, worst


def _slide(c, nodes0, y):
    """The global contact force with fiber B slid by y (mm) along y, past fiber A."""
    nodes = nodes0.copy()
    nodes[len(nodes0) // 2:, 1] += y
    return _assembled(c, nodes, c.surface.faces, want_tangent=False)[1]


def _one_face_per_point(monkeypatch):
    import tcpa.fem.contact.pairing as pairing
    monkeypatch.setattr(pairing, "BLEND", 1e-9)  # a point takes its nearest face alone


def test_blended_faces_keep_the_force_smooth_across_a_kinked_edge(monkeypatch):
    # B slides past A's kinked edges: with one face per point, the force on a point that crosses
    # an edge turns by the kink at once (a jump; on closed coils Newton cycled on it); with the
    # faces blended over the edge it changes smoothly. Measured by second differences along the
    # slide (h² f'' where smooth, the jump itself where not).
    nodes0, surf = _kinked_pair()
    c = Contact(surf, 1e3, exclusion=1e9, search=0.2, smoothing=1e-3)
    h = 1e-3
    ys = np.arange(0.0, 0.2, h)  # the faces are 0.39 mm wide around: edges are crossed
    f = np.array([_slide(c, nodes0, y) for y in ys])
    d2 = np.abs(f[2:] - 2 * f[1:-1] + f[:-2]).max(axis=1)
    _one_face_per_point(monkeypatch)
    f1 = np.array([_slide(c, nodes0, y) for y in ys])
    d2_one = np.abs(f1[2:] - 2 * f1[1:-1] + f1[:-2]).max(axis=1)
    typical = np.median(d2)
    assert d2_one.max() > 100 * typical, (d2_one.max(), typical)  # the test can fail
    assert d2.max() < 10 * typical, (d2.max(), typical)


def test_blending_keeps_the_total_contact_force_of_straight_fibers(monkeypatch):
    # straight parallel fibers pressed together: the blend weights of a regular grid of faces sum
    # to one, so blending changes the total force only by the faces' small kinks
    nodes, surf = two_fibers(0.99, around=16, layers=4)
    c = Contact(surf, 1e3, exclusion=1e9, search=0.1, smoothing=1e-4)
    F = c.total_force(c.evaluate(nodes, False))
    _one_face_per_point(monkeypatch)
    F1 = c.total_force(c.evaluate(nodes, False))
    assert F > 0 and F == pytest.approx(F1, rel=0.02)


@pytest.mark.parametrize("kind", [QUAD8, QUAD9, TRI6])
def test_face_shape_functions_are_nodal_and_their_derivatives_match_finite_differences(kind):
    quad = [(-1, -1), (1, -1), (1, 1), (-1, 1), (0, -1), (1, 0), (0, 1), (-1, 0)]
    ref = {QUAD8: quad, QUAD9: quad + [(0, 0)],
           TRI6: [(0, 0), (1, 0), (0, 1), (0.5, 0), (0.5, 0.5), (0, 0.5)]}[kind]
    assert np.allclose([face_shape(kind, float(a), float(b), 0.0)[0] for a, b in ref], np.eye(len(ref)),
                       atol=1e-14)
    a, b, h = 0.23, 0.31, 1e-6
    N, d, dd = face_shape(kind, a, b, 0.0)
    assert N.sum() == pytest.approx(1.0)
    for k, (da, db) in enumerate(((h, 0), (0, h))):
        Np, dp, _ = face_shape(kind, a + da, b + db, 0.0)
        Nm, dm, _ = face_shape(kind, a - da, b - db, 0.0)
        assert np.allclose((Np - Nm) / (2 * h), d[:, k], atol=1e-8)
        second = (dp - dm) / (2 * h)  # ∂/∂ξ_k of (∂N/∂ξ, ∂N/∂η)
        assert np.allclose(second[:, 0], dd[:, 0 if k == 0 else 1], atol=1e-6)
        assert np.allclose(second[:, 1], dd[:, 1 if k == 0 else 2], atol=1e-6)


@pytest.mark.parametrize("kind", [QUAD8, QUAD9, TRI6])
def test_face_shape_functions_are_the_element_types_of_the_vandermonde_construction(kind):
    # the closed form the contact kernels evaluate (numba) against tcpa.fem.elements' nodal basis
    # of the face's polynomial space: values, first and second derivatives
    et = element_type(FACE_KINDS[kind])
    lo, hi = (-0.1, 1.1) if kind == TRI6 else (-1.2, 1.2)
    pts = np.random.default_rng(7).uniform(lo, hi, (200, 2))
    N_ref, dN_ref = et.shape(pts)
    ddN_ref = et.second_derivatives(pts)
    for q, (a, b) in enumerate(pts):
        N, d, dd = face_shape(kind, a, b, 0.0)
        assert np.abs(N - N_ref[q]).max() < 1e-13
        assert np.abs(d - dN_ref[q]).max() < 1e-13
        assert np.abs(dd - ddN_ref[q][:, [0, 0, 1], [0, 1, 1]]).max() < 1e-13


def _t_junction(pen, radius=0.5, length=1.0, around=8):
    """Fiber A along z (its top cap at z = length) and fiber B along y above it, B's surface
    pen mm below A's cap plane: A's end pressed into B's side."""
    from tcpa.fem.contact.surface import end_caps

    m = swept_mesh(Straight(length), radius, 2, 0.0, around, 1, 1)
    n1 = len(m.nodes)
    b = m.nodes[:, [0, 2, 1]] - [0.0, 0.5 * length, 0.0]  # axis along y, centred on A's
    b[:, 2] += length + radius - pen
    nodes = np.vstack([m.nodes, b])
    blocks = [ElementBlock(bl.kind, bl.connectivity + k * n1, bl.annulus, bl.core)
              for k in (0, 1) for bl in m.blocks]
    ends = np.concatenate([m.node_groups["top"], m.node_groups["bottom"]])
    ends = np.concatenate([ends, ends + n1])
    arc, body = np.concatenate([m.node_param] * 2), np.repeat([0, 1], n1)
    surf = outer_surface(nodes, blocks, ends, arc, body)
    caps = end_caps(nodes, blocks, ends, arc, surf.faces.shape[1], body)
    return nodes, surf, caps, n1


def test_an_end_cap_pressed_into_a_fiber_is_pushed_back_and_its_tangent_is_consistent():
    pen = 0.02
    nodes, surf, caps, n1 = _t_junction(pen)
    assert caps.weight.sum() == pytest.approx(4 * math.pi * 0.25, rel=2e-3)  # four caps, π r² each
    c = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-4, caps=caps)
    r = c.evaluate(nodes, False)
    n_surface = surf.weight.size
    cap_gap = r.gap[n_surface:]
    # A's top cap points under B's lowest line penetrate by about pen (less off B's axis, where
    # B's surface rises as x² / 2r)
    assert -1.05 * pen < np.nanmin(cap_gap) < -0.8 * pen
    on_cap = r.point >= n_surface
    assert on_cap.any()
    F = c.slave_faces
    f = np.zeros(nodes.shape)
    for k in np.flatnonzero(on_cap):
        np.add.at(f, np.concatenate([F[r.sf[k]], surf.faces[r.mf[k]]]), r.fe[k].reshape(-1, 3))
    # the energy's gradient: its descent pushes A down and B up, with no net force
    assert f[:n1, 2].sum() > 0 > f[n1:, 2].sum()
    assert np.abs(f.sum(axis=0)).max() < 1e-9 * np.abs(f).sum()
    # the forces and tangent, caps included, against finite differences
    rng = np.random.default_rng(3)
    x = nodes + 1e-3 * rng.normal(size=nodes.shape)
    E0, f0, K0 = _assembled(c, x, F, surf.faces)
    d = rng.normal(size=x.shape)
    h = 1e-6
    Ep, fp, _ = _assembled(c, x + h * d, F, surf.faces)
    Em, fm, _ = _assembled(c, x - h * d, F, surf.faces)
    assert (Ep - Em) / (2 * h) == pytest.approx(f0 @ d.ravel(), rel=1e-6)
    fd = (fp - fm) / (2 * h)
    assert np.linalg.norm(K0 @ d.ravel() - fd) < 1e-6 * np.linalg.norm(fd)
    # without the caps nothing keeps A's end out of B's middle: no point of A's surface is under B
    plain = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-4).evaluate(nodes, False)
    on_a = surf.faces[c.pt_face[:n_surface], 0] < n1
    assert np.nanmin(np.where(on_a, plain.gap, np.inf)) > 0


def _same_result(a, b):
    for name in ("sf", "mf", "fe", "Ke", "gap", "near_pairs", "pass_p", "point", "anchor", "slip",
                 "pass_t"):
        u, v = getattr(a, name), getattr(b, name)
        assert (u is None) == (v is None), name
        if u is not None:
            assert u.shape == v.shape and np.array_equal(u, v), name
    assert a.energy == b.energy


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_an_evaluation_at_the_last_positions_equals_a_fresh_one(friction):
    # the search and projection of the last positions are reused at the same positions (Newton's
    # tangent at the trial it has just evaluated): every array as a fresh contact computes it,
    # with and without the tangent, and after another state in between
    nodes, surf = two_fibers(0.985, around=8, layers=1)
    rng = np.random.default_rng(7)
    x1 = nodes + 2e-3 * rng.normal(size=nodes.shape)
    x2 = x1.copy()
    x2[len(x2) // 2:, 1] += 0.05

    def fresh():
        return Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-3, friction=friction)

    c = fresh()
    first = c.evaluate(x1, False)
    assert len(first.sf) > 0
    _same_result(c.evaluate(x1, True), fresh().evaluate(x1, True))
    moved = c.evaluate(x2, True)
    _same_result(moved, fresh().evaluate(x2, True))
    _same_result(c.evaluate(x1, False), first)
    _same_result(c.evaluate(x1.copy(), True), fresh().evaluate(x1, True))
    with pytest.raises(ValueError):  # what the results share with the store cannot be changed
        moved.gap[0] = 0.0


def test_a_projection_that_leaves_for_another_face_has_no_gap_and_the_others_are_the_closest_points():
    from tcpa.fem.contact.projection import _gap_ws, project_candidates

    nodes, surf = two_fibers(0.985, around=8, layers=1)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.1)
    pts = c.slave_points(nodes)
    nf = len(surf.faces)
    # every slave point of fiber B's first faces against every face of fiber A: more candidates
    # than faces, so the faces' centre maps are shared
    cand_pt = np.repeat(np.arange(len(pts) // 2, len(pts) // 2 + 40), nf // 2)
    cand_face = np.tile(np.arange(nf // 2), 40)
    g, xi, eta, inside = project_candidates(nodes, c.slave_faces, c.slave_phi, c.pt_face, c.pt_q,
                                            surf.faces, surf.kind, cand_pt, cand_face)
    off = ~np.isfinite(g)
    assert 0 < off.sum() < len(g) and not inside[off].any()
    assert (np.maximum(np.abs(xi[off]), np.abs(eta[off])) > 1.5).all()
    N, dN, ddN, out = np.zeros(8), np.zeros((8, 2)), np.zeros((8, 3)), np.zeros((6, 3))
    for k in np.flatnonzero(~off)[::7]:
        p, f = cand_pt[k], cand_face[k]
        ref = _gap_ws(nodes[c.slave_faces[c.pt_face[p]]], c.slave_phi[c.pt_q[p]], nodes[surf.faces[f]],
                      surf.kind, 0.0, 0.0, N, dN, ddN, out)
        assert (g[k], xi[k], eta[k]) == ref[:3]
