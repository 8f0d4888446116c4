"""Coulomb friction between contact surfaces: the force and its (unsymmetric) tangent against
finite differences, a fiber slid along another (stick below μN, slip at μN, the return map on
reversal), and a rigid block pressed on a rigid plane and pulled through Newton's method."""

import numpy as np
import pytest

from tcpa.config import Solver
from tcpa.fem.assembly import State, Structure
from tcpa.fem.contact import Contact
from tcpa.fem.model import Equilibrium
from tcpa.solve.linear import LinearSolver
from tcpa.solve.newton import Timings, newton

from tests.fem.test_contact import two_fibers
from tests.fem.test_kernel import _material
from tests.support import blocks_of

MU = 0.3


def _forces(c, x, history, want_tangent=True):
    """(result, global force, global tangent or None) of the contact at nodal positions x."""
    r = c.evaluate(x, want_tangent, history)
    f = np.zeros(x.size)
    K = np.zeros((x.size, x.size)) if want_tangent else None
    for k in range(len(r.sf)):
        dofs = (3 * np.concatenate([c.slave_faces[r.sf[k]], c.surface.faces[r.mf[k]]])[:, None]
                + np.arange(3)).ravel()
        np.add.at(f, dofs, r.fe[k])
        if want_tangent:
            np.add.at(K, np.ix_(dofs, dofs), r.Ke[k])
    return r, f, K


@pytest.mark.parametrize("slide", [2e-4, 5e-3], ids=["stick", "slip"])
def test_friction_force_and_tangent_match_finite_differences(slide):
    nodes, surf = two_fibers(0.985, around=8, layers=1)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-3, friction=MU)
    rng = np.random.default_rng(4)
    x0 = nodes + 2e-3 * rng.normal(size=nodes.shape)
    history = c.commit(x0, None)
    assert len(history.keys) > 0
    x = x0.copy()
    x[len(x) // 2:, 2] += slide  # fiber B slid along the fibers' axis
    x[len(x) // 2:, 1] += 0.3 * slide
    r, f, K = _forces(c, x, history)
    assert r.slip.all() if slide > 1e-3 else not r.slip.any()
    assert np.abs(f.reshape(-1, 3).sum(axis=0)).max() < 1e-12 * np.abs(f).sum()  # no net force
    d = rng.normal(size=x.shape)
    h = 1e-7
    fp = _forces(c, x + h * d, history, False)[1]
    fm = _forces(c, x - h * d, history, False)[1]
    fd = (fp - fm) / (2 * h)
    assert np.linalg.norm(K @ d.ravel() - fd) < 1e-7 * np.linalg.norm(fd)
    asym = np.abs(K - K.T).max() / np.abs(K).max()
    assert asym > 1e-2 if slide > 1e-3 else asym < 1e-9  # slip: not symmetric; stick: a potential's


def _slid(c, nodes, y, history):
    """(axial force on fiber B, N; total normal contact force, N; result) with B slid by y mm
    along the fibers' axis."""
    x = nodes.copy()
    x[len(x) // 2:, 2] += y
    r, f, _ = _forces(c, x, history, False)
    return float(f.reshape(-1, 3)[len(x) // 2:, 2].sum()), c.total_force(r), r


def test_a_fiber_slid_along_another_sticks_below_mu_n_and_slips_at_mu_n():
    # two straight fibers pressed 0.015 mm into each other, B then slid along their axis: the
    # block-on-plane law. Stick: the axial force is ε_T y A (A: the area in contact, both
    # passes'); slip: μ N; back from slip, the anchors carry the slip: the force starts at μ N
    # and falls by ε_T s A as B slides back by s, until it slips the other way at -μ N.
    nodes, surf = two_fibers(0.985, around=16, layers=1)  # one face along: no pair begins
    eps = 1e4
    c = Contact(surf, eps, exclusion=1e9, search=0.1, smoothing=1e-3, friction=MU)
    h = c.commit(nodes, None)
    F0, N, r = _slid(c, nodes, 0.0, h)
    assert N > 1.0 and abs(F0) < 1e-12 * N
    touching = np.unique(r.point)
    area = float(c.pt_weight[touching].sum())
    p_pass = c.pressure(r)[touching] / 2  # one pass's pressure, MPa
    y = 0.25 * MU * p_pass.min() / eps
    F, N1, r1 = _slid(c, nodes, y, h)
    assert not r1.slip.any()
    assert N1 == pytest.approx(N, rel=1e-9)  # sliding along the axis changes no gap
    assert _slid(c, nodes, 2 * y, h)[0] == pytest.approx(2 * F, rel=1e-9)  # linear in y
    assert F == pytest.approx(eps * y * area, rel=2e-3)  # the blending weights sum to about 1
    y_slip = 3 * MU * p_pass.max() / eps
    F, N1, r1 = _slid(c, nodes, y_slip, h)
    assert r1.slip.all()
    assert F == pytest.approx(MU * N1, rel=1e-9)
    c0 = Contact(surf, eps, exclusion=1e9, search=0.1, smoothing=1e-3)
    assert abs(_slid(c0, nodes, y_slip, None)[0]) < 1e-12 * N  # frictionless: none
    # the slip committed (the return map), then B slid back
    x = nodes.copy()
    x[len(x) // 2:, 2] += y_slip
    h1 = c.commit(x, h)
    assert _slid(c, nodes, y_slip, h1)[0] == pytest.approx(MU * N1, rel=1e-9)
    F, _, r2 = _slid(c, nodes, y_slip - y, h1)
    assert not r2.slip.any()
    assert MU * N1 - F == pytest.approx(eps * y * area, rel=2e-3)
    F, N2, r3 = _slid(c, nodes, -y_slip, h1)
    assert r3.slip.all() and F == pytest.approx(-MU * N2, rel=1e-9)


def test_a_rigid_fiber_pressed_on_a_clamped_one_sticks_then_slips_through_newton():
    # A block on a plane, solved: fiber A clamped, fiber B rigid (tied to its reference point),
    # pressed on A by N along -x and then pulled along the axis by a held displacement u_z
    # (increments, each converged and committed). The support's reaction is the friction
    # force: growing with u_z while the fiber sticks, then μ times the contact force.
    from tcpa.fem.assembly import quadrature_block
    from tcpa.fem.contact import outer_surface
    from tcpa.geometry import Straight
    from tcpa.mesh import swept_mesh

    m = swept_mesh(Straight(1.0), 0.5, 2, 0.0, 16, 1, 1)
    n1 = len(m.nodes)
    nodes = np.vstack([m.nodes, m.nodes + [0.985, 0.0, 0.0]])  # overlapping: the first guess
    blocks = [quadrature_block(b.kind, b.connectivity + k * n1, nodes, np.concatenate([m.node_param] * 2),
                               "full") for k in (0, 1) for b in m.blocks]
    ends = np.concatenate([m.node_groups["top"], m.node_groups["bottom"]])
    surf = outer_surface(nodes, [type("B", (), {"kind": b.kind, "connectivity": b.conn})() for b in blocks],
                         np.concatenate([ends, ends + n1]), np.concatenate([m.node_param] * 2),
                         np.repeat([0, 1], n1))
    eps = 1e4
    contact = Contact(surf, eps, exclusion=1e9, search=0.1, smoothing=1e-4, friction=MU)
    S = Structure(nodes, blocks, np.arange(n1), np.arange(n1, 2 * n1), nodes[n1:].mean(axis=0),
                  np.array([False, True, True, True, True, True]), contact=contact)
    assert not S.symmetric
    mats = [_material(b, 23.0) for b in blocks]
    N = 0.5
    problem = Equilibrium(S, [mt[0] for mt in mats], [mt[1] for mt in mats], np.array([-N, 0.0, 0.0]))
    opts, solver = Solver(max_iterations=30), LinearSolver("pardiso")
    state, status = newton(problem, State(np.zeros_like(nodes)), opts, solver, Timings())
    assert status.converged
    state = S.commit(state)
    reactions, normal, area = [], [], []
    # stick up to u_z = μ p / ε_T ≈ 7e-5 mm, then slip; then back past the start
    path = np.concatenate([np.linspace(0.0, 4e-4, 21)[1:], np.linspace(4e-4, -4e-4, 41)[1:]])
    for uz in path:
        held = state.copy()
        held.u_ref[2] = uz
        S.apply_reference(held)
        state, status = newton(problem, held, opts, solver, Timings())
        assert status.converged
        cr = S.contact_state(state)
        reactions.append(status.evaluation.reaction[2])  # the support pulls B along +z
        normal.append(contact.total_force(cr))
        area.append(contact.pt_weight[np.unique(cr.point)].sum())
        state = S.commit(state)
    reactions, normal, area = np.array(reactions), np.array(normal), np.array(area)
    assert normal == pytest.approx(N, rel=2e-3)  # the contact force carries the load
    # stick: ε_T u_z A (A: the area in contact), below μ N
    assert reactions[:3] == pytest.approx(eps * path[:3] * area[:3], rel=2e-3)
    assert reactions[2] < MU * normal[2]
    # slip: μ times the contact force, then, pulled back, stick again (the force falls by ε_T A
    # per mm from μ N) until it slips the other way
    assert reactions[4:20] == pytest.approx(MU * normal[4:20], rel=1e-6)
    assert reactions[19] - reactions[20] == pytest.approx(eps * 2e-5 * area[20], rel=2e-3)
    assert reactions[-10:] == pytest.approx(-MU * normal[-10:], rel=1e-6)


def test_the_friction_force_is_mu_times_the_contact_force_in_slip_and_less_in_stick():
    nodes, surf = two_fibers(0.985, around=16, layers=1)
    c = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-3, friction=MU)
    h = c.commit(nodes, None)
    _, N0, r0 = _slid(c, nodes, 0.0, h)
    assert c.friction_force(r0) < 1e-12 * N0  # at the anchors: no slip yet (round-off)
    F, N, r = _slid(c, nodes, 0.05, h)
    assert r.slip.all() and c.friction_force(r) == pytest.approx(MU * N, rel=1e-9) == pytest.approx(F)
    F, N, r = _slid(c, nodes, 1e-5, h)
    assert not r.slip.any() and 0 < c.friction_force(r) < MU * N
    assert c.friction_force(r) == pytest.approx(F, rel=1e-9)
    frictionless = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-3)
    assert frictionless.friction_force(frictionless.evaluate(nodes, False)) == 0.0
