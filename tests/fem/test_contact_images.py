"""The periodic cell's contact with its own images: the gaps are the full coil's, the contact's
tangent (on the nodes, the pitch change δ and the rotation φ) is the derivative of its residual,
and a heated homochiral cell closes instead of passing through its neighbours."""

import numpy as np
import pytest

import tcpa
from tcpa.fem.model import build_model
from tests.support import directional_differences

# the paper's parametric coil (D 3.36, d 1 mm) with a small pitch: its turns are near each other
CLOSE = {"model.kind": "periodic", "output.xdmf": False, "geometry.coil_diameter": 3.36,
         "geometry.pitch": 1.2, "twist.surface_angle": 42.0, "twist.partitions": 5,
         "loading.load": 0.0, "loading.T_end": 140.0}


def _cfg(**changes):
    return tcpa.Config.default().replace(**{**CLOSE, **changes})


def test_the_cells_gaps_to_its_images_are_the_full_coils_gaps_between_turns():
    cell = build_model(_cfg())
    coil = build_model(_cfg(**{"model.kind": "coil", "geometry.turns": 3.0}))
    g_cell = cell.min_gap(cell.initial_state())
    g_coil = coil.min_gap(coil.initial_state())
    assert 0.1 < g_cell < 0.25  # near: within the search distance d / 4
    assert g_cell == pytest.approx(g_coil, rel=1e-6)


def _pressed(torque_free: bool):
    """A cell pressed into its images: the pitch shortened until the gap is about -6 µm, the
    nodes perturbed."""
    m = build_model(_cfg(**{"periodic.torque_free": torque_free}))
    st = m.structure
    s = m.initial_state()
    rng = np.random.default_rng(1)
    s.u[st.free_nodes] += 2e-4 * rng.normal(size=(len(st.free_nodes), 3))
    s.u_ref[2] = -0.205
    if torque_free:
        s.psi[2] = 0.01
    st.apply_reference(s)
    return m, s


@pytest.mark.parametrize("torque_free", [False, True], ids=["rotation held", "torque-free"])
def test_the_image_contacts_tangent_is_the_residuals_derivative(torque_free):
    m, s = _pressed(torque_free)
    st = m.structure
    p = m.problem(100.0, 0.0)
    cr = st.contact_state(s)
    assert cr.n_active > 5 and -0.02 < m.min_gap(s) < 0.0
    ev = p.evaluate(s, True)
    K = st.matrix(ev.tangent)
    assert abs(K - K.T).max() < 1e-9 * abs(K).max()
    assert ev.gap == pytest.approx(m.min_gap(s))
    # directions on the contact's own unknowns: the slave and master nodes, δ and φ
    nodes = np.unique(st.contact.surface.faces)
    red = np.full(len(m.mesh.nodes), -1)
    red[st.free_nodes] = np.arange(len(st.free_nodes))
    dofs = (3 * red[nodes[red[nodes] >= 0]][:, None] + np.arange(3)).ravel()
    rng = np.random.default_rng(2)
    h = 1e-7
    for globals_only in (False, True):
        v = np.zeros(st.n_dofs)
        if not globals_only:
            v[dofs] = rng.normal(size=len(dofs))
        v[st.rp:] = rng.normal(size=st.n_dofs - st.rp)
        v[st.held] = 0.0
        fd, dE = directional_differences(p, st, s, v, h)
        assert np.linalg.norm(fd - K @ v) < 1e-5 * np.linalg.norm(fd)
        assert dE == pytest.approx(float(ev.residual @ v), rel=1e-6)


def test_a_heated_homochiral_cell_closes_instead_of_passing_through_its_images():
    base = _cfg(**{"geometry.pitch": 2.0, "twist.chirality": "homochiral"})
    res = tcpa.simulate(base, keep_fields=False)
    c = res.curve
    d = base.geometry.fiber_diameter
    touching = c["contact_force"] > 0
    assert touching.any() and touching.iloc[-1]
    # no interpenetration deeper than 1 % of d at any increment
    assert np.nanmin(c["min_gap"].to_numpy()) > -0.01 * d
    # closed: the pitch stays within 2 % of its value at first contact, above the fiber diameter
    first = c["length"][touching].iloc[0]
    assert (np.abs(c["length"][touching] - first) < 0.02 * first).all()
    assert c["length"].iloc[-1] > d
    timed = res.summary["timings_s"]  # the contact with the images is timed as the coil's is
    assert 0.0 < timed["contact"] < timed["total"]
    # without contact the same cell passes through its images
    free = tcpa.simulate(base.replace(**{"contact.enabled": False}), keep_fields=False)
    assert free.final("length") < 0.9 * d and free.summary["timings_s"]["contact"] == 0.0


def test_a_short_cell_takes_more_image_segments_and_gives_the_same_gaps():
    # 5° elements: the 45° cell has nine layers, the 5° cell one
    fine = {"mesh.per_turn": 72}
    long = build_model(_cfg(**fine))
    short = build_model(_cfg(**fine, **{"periodic.angle": 5.0}))
    assert len(short.structure.contact.turns) > len(long.structure.contact.turns)
    assert short.min_gap(short.initial_state()) == pytest.approx(long.min_gap(long.initial_state()), rel=1e-9)
