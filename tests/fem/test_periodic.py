"""The helical-periodic cell: its end faces match under the screw, the constraint holds in every
state, its reduced tangent is the derivative of its reduced residual, and its answer does not
depend on the segment angle."""

import numpy as np
import pytest

import tcpa
from tcpa.fem.cells import PeriodicModel
from tcpa.fem.model import build_model
from tests.support import TIGHT_NEWTON_KEYS, directional_differences

CELL = {"model.kind": "periodic", "contact.enabled": False, "output.xdmf": False,
        "loading.T_end": 63.0, "loading.temperature_step": 20.0, "loading.load_increments": 1}


def _cfg(**changes):
    return tcpa.Config.default().replace(**{**CELL, **changes})


@pytest.fixture(scope="module")
def cell():
    return build_model(_cfg())


def test_the_back_face_is_the_front_face_turned_and_lifted(cell):
    st = cell.structure
    assert isinstance(cell, PeriodicModel)
    X = cell.mesh.nodes
    rise = cell.config.geometry.pitch * cell.config.periodic.angle / 360.0
    assert np.allclose(X[st.back], X[st.partner] @ st.Q.T + [0, 0, rise], atol=1e-12)
    assert np.isclose(np.linalg.det(st.Q), 1.0) and np.isclose(st.Q[0, 0], np.cos(np.pi / 4))


def test_constraint_holds_and_tangent_is_the_residuals_derivative(cell):
    st = cell.structure
    rng = np.random.default_rng(3)
    s = st.update(cell.initial_state(), 1e-3 * rng.normal(size=st.n_dofs))
    u_back = s.u[st.partner] @ st.Q.T + [0, 0, st.fraction * s.u_ref[2]]
    assert np.array_equal(s.u[st.back], u_back)
    p = cell.problem(80.0, 0.1)
    ev = p.evaluate(s, True)
    K = st.matrix(ev.tangent)
    assert abs(K - K.T).max() < 1e-9 * abs(K).max()
    for _ in range(3):
        v = rng.normal(size=st.n_dofs)
        v[st.held] = 0.0
        fd, _ = directional_differences(p, st, s, v, 1e-6)
        assert np.linalg.norm(fd - K @ v) < 1e-6 * np.linalg.norm(fd)
    # the energy's derivative along v is the residual's projection (a conservative problem)
    v = rng.normal(size=st.n_dofs)
    v[st.held] = 0.0
    _, dE = directional_differences(p, st, s, v, 1e-6)
    assert dE == pytest.approx(float(ev.residual @ v), rel=1e-6)


def test_the_answer_does_not_depend_on_the_segment_angle():
    # 45° and 90° cells of the same element size: one layer and two
    # both converged to the digits compared
    a = tcpa.simulate(_cfg(**{"periodic.angle": 45.0, **TIGHT_NEWTON_KEYS}))
    b = tcpa.simulate(_cfg(**{"periodic.angle": 90.0, **TIGHT_NEWTON_KEYS}))
    assert b.summary["mesh"]["layers"] == 2 * a.summary["mesh"]["layers"]
    for col in ("length", "coil_diameter", "twist_per_length"):
        assert np.allclose(a.curve[col], b.curve[col], rtol=1e-7, atol=1e-12), col


def test_an_isometric_cell_held_where_a_load_left_it_carries_that_load():
    P = 0.1
    iso_t = tcpa.simulate(_cfg(**{"loading.load": P}))
    p0, p_hot = iso_t.model.length, iso_t.final("length")
    iso_m = tcpa.simulate(_cfg(**{"loading.mode": "isometric", "loading.load": 0.0,
                                  "loading.prestrain": (p_hot - p0) / p0}))
    assert iso_m.final("length") == pytest.approx(p_hot, rel=1e-12)
    assert iso_m.final("force") == pytest.approx(P, rel=1e-4)


def test_a_free_cell_loaded_stretches_and_a_heated_homochiral_one_contracts():
    res = tcpa.simulate(_cfg(**{"loading.T_end": 122.0}))
    loaded = res.summary["length_loaded_mm"]
    assert loaded > res.config.geometry.pitch  # the weight stretches the coil
    assert res.final("stroke_percent") > 10.0  # and heating contracts it (the paper's coil)
    assert res.curve["coil_diameter"].iloc[-1] > res.curve["coil_diameter"].iloc[0]


@pytest.mark.parametrize("changes", [
    {"periodic.torque_free": True},
    {"model.kind": "fiber", "fiber.periodic": True, "fiber.layers": 2, "fiber.length": 1.0,
     "twist.surface_angle": 42.0}], ids=["torque-free cell", "straight segment"])
def test_the_rotation_unknowns_tangent_is_the_residuals_derivative(changes):
    m = build_model(_cfg(**changes))
    st = m.structure
    rng = np.random.default_rng(0)
    dq = 1e-3 * rng.normal(size=st.n_dofs)
    dq[st.held] = 0.0
    s = st.update(st.update(m.initial_state(), dq), np.r_[np.zeros(st.n_dofs - 1), 0.05])
    assert s.psi[2] != 0.0  # a finite rotation
    p = m.problem(80.0, 0.1)
    ev = p.evaluate(s, True)
    K = st.matrix(ev.tangent)
    assert abs(K - K.T).max() < 1e-9 * abs(K).max()
    for _ in range(3):
        v = rng.normal(size=st.n_dofs)
        v[st.held] = 0.0
        fd, _ = directional_differences(p, st, s, v, 1e-6)
        assert np.linalg.norm(fd - K @ v) < 1e-6 * np.linalg.norm(fd)
    # the constraint holds: the back face is the front face turned by Q and the extra rotation
    c, sn = np.cos(st.fraction * s.psi[2]), np.sin(st.fraction * s.psi[2])
    R = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
    x_back = (m.mesh.nodes[st.partner] + s.u[st.partner]) @ (R @ st.Q).T + [0, 0, st.rise + st.fraction * s.u_ref[2]]
    assert np.allclose(m.mesh.nodes[st.back] + s.u[st.back], x_back, atol=1e-12)


def test_a_torque_free_cell_turns_and_carries_no_torque():
    res = tcpa.simulate(_cfg(**{"periodic.torque_free": True, "loading.T_end": 122.0,
                                "loading.temperature_step": 10.0}))
    assert abs(res.final("rotation_deg")) > 1.0  # heated, the free coil turns about its axis
    held = tcpa.simulate(_cfg(**{"loading.T_end": 122.0, "loading.temperature_step": 10.0}))
    assert held.final("rotation_deg") == 0.0
    assert res.final("stroke_percent") != pytest.approx(held.final("stroke_percent"), rel=1e-3)


def test_calculix_law_offers_its_tangents_symmetric_part():
    # the cell with CalculiX's thermal kinematics: an unsymmetric reduced tangent, whose
    # symmetric part's upper triangle Newton may factorise in its place (tcpa.solve.newton)
    m = build_model(_cfg(**{"material.thermal_measure": "gradient", "material.thermal_strain": "secant"}))
    st = m.structure
    rng = np.random.default_rng(5)
    s = st.update(m.initial_state(), 1e-3 * rng.normal(size=st.n_dofs))
    p = m.problem(80.0, 0.1)
    data = p.evaluate(s, True).tangent
    K = st.matrix(data).toarray()
    assert np.abs(K - K.T).max() > 1e-6 * np.abs(K).max()
    upper = p.symmetric_part(data).toarray()
    assert np.allclose(upper, np.triu(0.5 * (K + K.T)), rtol=0, atol=1e-13 * np.abs(K).max())
