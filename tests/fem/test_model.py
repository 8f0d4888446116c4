"""The model kinds behind one interface: how each is built and constrained, its load and length,
its equilibrium problem, the path predictor, and the curve columns it measures."""

import numpy as np
import pytest

from tcpa.config import config_from_dict
from tcpa.fem.assembly import State
from tcpa.fem.model import CoilModel, Equilibrium, FiberModel, build_model
from tests.support import COARSE_COIL


@pytest.fixture(scope="module")
def coil():
    return build_model(config_from_dict({**COARSE_COIL, "loading": {"load": 0.1}}))


@pytest.fixture(scope="module")
def fiber():
    return build_model(config_from_dict({"model": {"kind": "fiber"}, "fiber": {"layers": 4},
                                         "twist": {"partitions": 2}, "loading": {"load": 0.2}}))


def test_each_kind_is_built_with_its_own_ends(coil, fiber):
    assert isinstance(coil, CoilModel) and isinstance(fiber, FiberModel)
    theta = coil.mesh.node_param  # the end faces lie at the helix's first and last parameter
    top, bottom = coil.mesh.node_groups["top"], coil.mesh.node_groups["bottom"]
    assert np.allclose(theta[bottom], 0.0) and np.allclose(theta[top], coil.centerline.param_end)
    assert set(coil.structure.rigid) == set(bottom) and set(fiber.structure.rigid) == set(fiber.mesh.node_groups["top"])
    # the coil's rigid end: only the rotation about its axis held (the paper's end); the fiber's
    # top: free to rotate about z, pulled along +z
    assert coil.structure.fixed_ref.tolist() == [False] * 5 + [True]
    assert fiber.structure.fixed_ref.tolist() == [True, True, False, True, True, False]
    assert coil.load_vector(2.0).tolist() == [0.0, 0.0, -2.0]
    assert fiber.load_vector(2.0).tolist() == [0.0, 0.0, 2.0]
    assert coil.length == pytest.approx(0.5 * 4.57) and fiber.length == pytest.approx(20.0)


def test_length_follows_the_reference_point(coil, fiber):
    s = coil.initial_state()
    s.u_ref[2] = -0.3  # the coil's end moves down: it gets longer
    assert coil.length_of(s) == pytest.approx(coil.length + 0.3)
    f = fiber.initial_state()
    f.u_ref[2] = 0.3
    assert fiber.length_of(f) == pytest.approx(fiber.length + 0.3)


def test_unloaded_body_at_its_stress_free_temperature_is_in_equilibrium(coil):
    T0 = coil.config.loading.T0
    ev = coil.problem(T0, 0.0).evaluate(coil.initial_state(), False)
    assert np.abs(ev.residual).max() < 1e-12 and ev.energy == 0.0 and ev.tangent is None
    # the load enters as the reference point's external force, nothing else
    ev = coil.problem(T0, 0.1).evaluate(coil.initial_state(), True)
    rp = coil.structure.rp
    assert ev.residual[rp: rp + 3].tolist() == pytest.approx([0.0, 0.0, 0.1])
    assert np.abs(ev.residual[:rp]).max() == 0.0
    upper, full = coil.problem(T0, 0.1).matrices(ev.tangent)
    assert upper.shape == full.shape == (coil.structure.n_dofs,) * 2


def test_heating_gives_thermal_forces_and_the_problem_knows_its_contact(coil):
    p = coil.problem(80.0, 0.0)
    assert isinstance(p, Equilibrium)
    assert np.abs(p.evaluate(coil.initial_state(), False).residual).max() > 1e-3
    assert p.max_penetration == pytest.approx(0.01 * coil.config.geometry.fiber_diameter)


def test_predictor_extrapolates_linearly_and_keeps_the_end_rigid(coil):
    rng = np.random.default_rng(1)
    a = coil.initial_state()
    b = State(rng.normal(size=a.u.shape) * 1e-3, np.array([0.0, 0.0, -0.1]), np.array([0.01, 0.02, 0.0]))
    coil.structure.apply_reference(b)
    g = coil.extrapolate(b, a, 0.5)
    free = coil.structure.free_nodes
    assert np.allclose(g.u[free], 1.5 * b.u[free])
    assert np.allclose(g.u_ref, 1.5 * b.u_ref) and np.allclose(g.psi, 1.5 * b.psi)
    placed = g.copy()
    coil.structure.apply_reference(placed)
    assert np.array_equal(placed.u, g.u)  # the rigid end's nodes already follow u_ref and ψ


def test_each_kind_measures_its_own_columns(coil, fiber):
    assert coil.curve_columns == ("contact_force", "contact_points", "min_gap")
    cols, fields = coil.measures(coil.initial_state(), None)
    assert cols["contact_force"] == 0.0 and cols["contact_points"] == 0
    assert set(fields) == set(coil.field_names) == {"contact_gap", "contact_pressure"}
    assert not coil.touching(coil.initial_state()) and not coil.penetrates(coil.initial_state())
    assert fiber.curve_columns == ("twist_rate", "axial_strain", "torque")
    s = fiber.initial_state()
    (z1, _), (z2, _) = fiber.sections
    s.u[:, 2] = 1e-3 * fiber.mesh.nodes[:, 2]  # a uniform axial strain of 1e-3
    ev = fiber.problem(23.0, 0.0).evaluate(s, False)
    cols, fields = fiber.measures(s, ev)
    assert cols["axial_strain"] == pytest.approx(1e-3) and cols["twist_rate"] == pytest.approx(0.0, abs=1e-15)
    assert cols["torque"] == ev.reaction[5] and fields == {}


def test_the_time_spent_on_contact_is_counted_and_is_zero_without_it(coil):
    st = coil.structure
    before, evaluated = st.contact_seconds, st.contact.seconds
    coil.problem(80.0, 0.0).evaluate(coil.initial_state(), True)
    assert st.contact.seconds > evaluated  # the evaluation's search, through the structure
    assert st.contact_seconds - before >= st.contact.seconds - evaluated > 0.0
    evaluated = st.contact.seconds
    st.contact_state(coil.initial_state())  # a caller outside the assembly counts too
    assert st.contact.seconds > evaluated
    off = build_model(config_from_dict({**COARSE_COIL, "contact": {"enabled": False}}))
    off.problem(80.0, 0.0).evaluate(off.initial_state(), True)
    assert off.structure.contact is None and off.structure.contact_seconds == 0.0


def test_a_pattern_grown_by_contact_pairs_asks_for_nested_dissection_single_factors_and_keeps_its_arrays():
    m = build_model(config_from_dict(COARSE_COIL))  # its own: the pattern is grown here
    st = m.structure
    p = m.problem(80.0, 0.0)
    # the solver picks the ordering by its flop count; double factors for the free coil
    assert not st.contact_coupled and p.ordering is None and p.factor_precision == "double"
    nf = len(st.contact.surface.faces)
    f = 3
    assert np.array_equal(st.contact.slave_faces[f], st.contact.surface.faces[f])
    arrays = (st.indptr, st.indices, st.upper_indptr, st.upper_indices)
    st.restore_pattern(np.array([f * nf + f]))  # a face against itself: nodes of one element
    assert all(a is b for a, b in zip((st.indptr, st.indices, st.upper_indptr, st.upper_indices),
                                      arrays))  # the same arrays: the solver keeps its analysis
    # and so it is not coupled by contact: a resumed run, whose fresh solver analyses this
    # pattern anew, must be told what the uninterrupted run's solver analysed it with
    assert not st.contact_coupled and p.ordering is None and p.factor_precision == "double"
    far = (f + nf // 2) % nf  # a face half the surface away: a pair that couples new nodes
    st.restore_pattern(np.array([f * nf + far]))
    assert st.indptr is not arrays[0] and len(st.indices) > len(arrays[1])
    assert st.contact_coupled and p.ordering == 2 and p.factor_precision == "single"
    # the tangent's values still fit the grown pattern's positions
    assert p.evaluate(m.initial_state(), True).tangent.shape == (len(st.indices),)


@pytest.mark.parametrize("law, friction, part, precision", [
    ("gradient", 0.0, True, "single"),  # CalculiX's law: its symmetric part, only a preconditioner
    ("gradient", 0.3, False, "double"),  # friction's skew part is not small: the tangent itself
    ("linear", 0.0, False, "double"),  # symmetric: the free coil's factors solve alone
])
def test_the_symmetric_part_of_calculixs_tangent_is_factorised_in_single_precision(law, friction,
                                                                                     part, precision):
    doc = {**COARSE_COIL, "material": {**COARSE_COIL.get("material", {}), "thermal_measure": law},
           "contact": {**COARSE_COIL.get("contact", {}), "friction": friction}}
    m = build_model(config_from_dict(doc))
    p = m.problem(80.0, 0.0)
    assert not m.structure.contact_coupled
    assert p.factor_precision == precision
    tangent = p.evaluate(m.initial_state(), True).tangent
    assert (p.symmetric_part(tangent) is not None) == part


def test_a_pattern_grown_pair_by_pair_is_the_one_built_at_once_with_its_scatter_positions():
    # growth maps the blocks' scatter positions onto the grown pattern and leaves the pattern as
    # it is where the new pairs' nodes are coupled already: the same pattern and positions as a
    # structure built with every pair at once, and as a search of the positions in it
    from tcpa.fem.kernel import free_pair_positions

    grown = build_model(config_from_dict(COARSE_COIL)).structure
    nf = len(grown.contact.surface.faces)
    at_end = np.flatnonzero((grown._status[grown.contact.slave_faces[:nf]] == 2).any(axis=1))
    assert len(at_end)  # faces with nodes on the rigid end: their pairs couple its six DOFs
    f, e = 3, int(at_end[0])
    keys = [f * nf + (f + nf // 2) % nf, f * nf + f + 1, e * nf + (e + nf // 3) % nf,
            ((f + nf // 2) % nf) * nf + f, f * nf + (f + nf // 2 + 1) % nf]
    sizes = []
    for k in keys:
        grown.restore_pattern(np.array([k]))
        sizes.append(len(grown.indices))
    assert sizes[0] < sizes[2] and sizes[2] == sizes[3]  # the reverse pair couples nothing new
    once = build_model(config_from_dict(COARSE_COIL)).structure
    once.restore_pattern(np.array(sorted(keys)))
    assert np.array_equal(grown.indptr, once.indptr) and np.array_equal(grown.indices, once.indices)
    for pos, b in zip(grown.pos, grown.blocks):
        assert np.array_equal(pos, free_pair_positions(b.conn, grown.dof_map, grown.indptr,
                                                       grown.indices))
    assert np.array_equal(grown._contact_pos, once._contact_pos)
