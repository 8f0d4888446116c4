"""The 3D model against independent answers (issue 3): the exact layered-cylinder solution of a
heated straight twisted fiber, and the classical open-coiled spring."""

import math

import pytest

from tcpa.analytic import layered_cylinder
from tcpa.config import Config
from tcpa.materials import Isotropic, fiber_material, core_material
from tcpa.verification import fiber_vs_analytic, spring_vs_formula


def test_analytic_isotropic_cylinder_expands_freely():
    iso = Isotropic(1000.0, 0.3, 1e-4)
    s = layered_cylinder(iso, iso, 33.0, 23.0, "integral", 23.0, 0.5, 42.0, 1, 5, "mean")
    assert s.axial_strain == pytest.approx(1e-3, rel=1e-12)
    assert s.u[-1] == pytest.approx(0.5e-3, rel=1e-12)
    assert abs(s.twist_rate) < 1e-15


def test_analytic_untwisted_fiber_reduces_to_axial_thermal_strain():
    fib = fiber_material(Config())
    s = layered_cylinder(fib, core_material(Config()), 28.0, 23.0, "integral", 23.0, 0.5, 0.0, 1, 5, "mean")
    assert s.axial_strain == pytest.approx(fib.thermal_strains(28.0, 23.0, "integral", 23.0)[0], rel=1e-10)
    assert s.twist_rate == 0.0


def test_analytic_converges_with_radial_refinement():
    fib, core = fiber_material(Config()), core_material(Config())
    k = [layered_cylinder(fib, core, 28.0, 23.0, "integral", 23.0, 0.5, 42.0, 1, 5, "continuous",
                          elements_per_layer=n).twist_rate for n in (2, 8, 32)]
    assert abs(k[1] - k[2]) < 1e-9 * abs(k[2]) and abs(k[0] - k[2]) < 1e-6 * abs(k[2])


def test_analytic_sign_right_handed_fiber_untwists_on_heating():
    fib, core = fiber_material(Config()), core_material(Config())
    right = layered_cylinder(fib, core, 28.0, 23.0, "integral", 23.0, 0.5, 42.0, +1, 5, "mean")
    left = layered_cylinder(fib, core, 28.0, 23.0, "integral", 23.0, 0.5, 42.0, -1, 5, "mean")
    assert right.twist_rate < 0 < left.twist_rate
    assert right.twist_rate == pytest.approx(-left.twist_rate)


@pytest.mark.slow
@pytest.mark.parametrize("angle,partitions,sampling", [
    (0.0, 5, "mean"), (31.0, 5, "mean"), (42.0, 5, "mean"), (60.0, 5, "mean"),
    (42.0, 20, "mean"), (42.0, 5, "continuous"), (31.0, 5, "outer"),
])
def test_straight_fiber_matches_layered_cylinder_in_the_linear_regime(angle, partitions, sampling):
    c = fiber_vs_analytic(angle, partitions, sampling, T_end=28.0)
    # The axial strain is a difference of the axial contraction and the twist coupling and nearly
    # vanishes near α_f = 31° (-7e-6): it is compared on the scale of the free axial thermal
    # strain |ε11| (1.3e-4 here), or its own size where that is larger. The 3D model is also
    # geometrically nonlinear: (κ r)²/2 ~ 1e-6 is part of its axial strain.
    scale = max(abs(c.exact_axial_strain),
                abs(fiber_material(c.config).thermal_strains(28.0, 23.0, "integral", 23.0)[0]))
    assert abs(c.axial_strain - c.exact_axial_strain) < 0.01 * scale, c
    if angle == 0.0:
        assert abs(c.twist_rate) < 1e-3 * abs(c.exact_axial_strain) / 0.5
    else:
        assert abs(c.twist_error) < 0.01, c


@pytest.mark.slow
def test_hex27_fiber_matches_layered_cylinder():
    c = fiber_vs_analytic(42.0, 5, "mean", T_end=28.0, element="hex27", integration="full")
    assert abs(c.axial_strain / c.exact_axial_strain - 1) < 0.01, c
    assert abs(c.twist_error) < 0.01, c


@pytest.mark.slow
def test_blocked_torque_matches_layered_cylinder():
    c = fiber_vs_analytic(31.0, end_rotation="fixed", T_end=28.0)
    assert abs(c.torque_error) < 0.01, c
    assert abs(c.axial_error) < 0.01, c


@pytest.mark.slow
def test_slender_spring_matches_open_coiled_formula():
    c = spring_vs_formula(10.0, 1.0, 2.0, 6)  # D/d = 10
    assert abs(c.error) < 0.03, c


@pytest.mark.parametrize("angle", [0.0, 31.0, 42.0])
def test_the_translation_periodic_segment_is_the_layered_cylinder(angle):
    """A 1 mm straight segment (2 layers) tied to itself by translation, its twist free: no end
    effects, so it is the infinite twisted cylinder of the exact solution (small ΔT)."""
    import tcpa
    from tcpa.analytic import layered_cylinder

    cfg = tcpa.Config.default().replace(**{
        "model.kind": "fiber", "fiber.periodic": True, "fiber.layers": 2, "fiber.length": 1.0,
        "twist.surface_angle": angle, "loading.load": 0.0, "loading.T_end": 28.0,
        "loading.load_increments": 1, "output.xdmf": False,
        # double factors: the untwisted segment's twist then vanishes to rounding (single ones
        # solve to 1e-4 of the residual and leave 5e-9 rad/mm, within Newton's tolerance)
        "solver.factor_precision": "double"})
    r = tcpa.simulate(cfg)
    row = r.curve.iloc[-1]
    ld, g = r.config.loading, r.config.geometry
    ex = layered_cylinder(r.model.fiber, r.model.core, 28.0, ld.T0, "integral", ld.T0, g.fiber_radius,
                          angle, cfg.fiber_twist_sign, 5, "mean", 0.0, axial_force=0.0, torque=0.0)
    scale = abs(layered_cylinder(r.model.fiber, r.model.core, 28.0, ld.T0, "integral", ld.T0,
                                 g.fiber_radius, 0.0, 1, 5, "mean", 0.0).axial_strain)
    # the axial strain within 0.5 % of the free thermal strain (it passes through zero near 31°)
    assert abs(row["axial_strain"] - ex.axial_strain) < 0.005 * scale
    if angle:
        assert row["twist_rate"] == pytest.approx(ex.twist_rate, rel=0.005)
    else:
        assert abs(row["twist_rate"]) < 1e-12
