"""The load modes on the coarse coil (contact off, so that the equilibrium at a given length,
load and temperature is unique): isotonic and isometric tests agree with each other, the passive
force is the isotonic stiffness's, and a heating-cooling cycle closes."""

import pytest

import tcpa
from tests.support import COARSE_COIL, TIGHT_NEWTON_KEYS

pytestmark = pytest.mark.slow

HEAT = {"loading.T0": 23.0, "loading.T_end": 63.0, "loading.temperature_step": 10.0,
        "loading.load_increments": 2, "contact.enabled": False, "output.xdmf": False}


def _cfg(**changes):
    base = tcpa.Config.default().replace(
        **{f"{s}.{k}": v for s, kv in COARSE_COIL.items() for k, v in kv.items()}, **HEAT)
    return base.replace(**changes)


def _isometric(prestrain, **changes):
    return tcpa.simulate(_cfg(**{"loading.mode": "isometric", "loading.load": 0.0,
                                 "loading.prestrain": prestrain, **changes}))


def test_the_end_held_where_a_load_left_it_carries_that_load():
    P = 0.1
    iso_t = tcpa.simulate(_cfg(**{"loading.load": P}))
    L0, L_hot = iso_t.model.length, iso_t.final("length")
    iso_m = _isometric((L_hot - L0) / L0)
    # held at L_hot from T0 on and heated to T_end, the end carries the load that left it there
    assert iso_m.curve["length"].iloc[-1] == pytest.approx(L_hot, rel=1e-12)
    assert iso_m.final("force") == pytest.approx(P, rel=1e-4)
    # and the other way: the blocked force hung as a weight from T0 on gives back that length
    F = iso_m.final("force")
    again = tcpa.simulate(_cfg(**{"loading.load": F}))
    assert again.final("length") == pytest.approx(L_hot, rel=1e-6)
    s = iso_m.summary["performance"]
    assert s["mode"] == "isometric" and s["force_at_T_end_N"] == pytest.approx(F)
    assert s["peak_force_N"] >= F and s["peak_blocked_force_N"] == pytest.approx(s["peak_force_N"] - s["passive_force_N"])
    assert iso_m.final("stress") == pytest.approx(F / iso_m.model.cross_section)


def test_passive_force_is_zero_unstretched_and_linear_with_the_isotonic_stiffness():
    zero = _isometric(0.0, **{"loading.T_end": 33.0})
    assert abs(zero.curve[zero.curve["step"] == 1]["force"]).max() < 1e-9
    P = 1e-3
    soft = tcpa.simulate(_cfg(**{"loading.load": P, "loading.T_end": 33.0}))
    L0 = soft.model.length
    k = P / ((soft.summary["length_loaded_mm"] - L0) / L0)  # N per unit strain
    forces = []
    for eps in (1e-4, 2e-4):
        r = _isometric(eps, **{"loading.T_end": 33.0})
        forces.append(r.summary["performance"]["passive_force_N"])
        assert forces[-1] == pytest.approx(k * eps, rel=2e-3)
    assert forces[1] == pytest.approx(2 * forces[0], rel=2e-3)


def test_a_heating_cooling_cycle_closes_on_itself():
    # converged far below the default tolerances, so that the branches can agree to 1e-7 mm
    res = tcpa.simulate(_cfg(**{"loading.load": 0.1, "loading.cycle": True, **TIGHT_NEWTON_KEYS}))
    cool = res.curve[res.curve["step"] == 3]
    heat = res.curve[res.curve["step"] == 2]
    assert cool["temperature"].tolist() == [53.0, 43.0, 33.0, 23.0]
    # the same temperatures give the same lengths on both branches (elastic, frictionless)
    for T in (33.0, 43.0, 53.0):
        a = heat[heat["temperature"] == T]["length"].iloc[0]
        b = cool[cool["temperature"] == T]["length"].iloc[0]
        assert b == pytest.approx(a, abs=1e-7)
    assert res.summary["performance"]["cycle_length_change_mm"] == pytest.approx(0.0, abs=1e-7)
    iso = _isometric(0.05, **{"loading.cycle": True, **TIGHT_NEWTON_KEYS})
    assert iso.summary["performance"]["cycle_force_change_N"] == pytest.approx(0.0, abs=1e-7)


def test_isotonic_work_is_the_load_times_the_contraction():
    res = tcpa.simulate(_cfg(**{"loading.load": 0.1, "loading.T_end": 123.0, "loading.temperature_step": 20.0}))
    s = res.summary["performance"]
    L_loaded = res.summary["length_loaded_mm"]
    assert s["work_mJ"] == pytest.approx(0.1 * (L_loaded - res.final("length")), rel=1e-12)
    m = res.config.material.density * 1e-9 * res.model.cross_section * res.model.fiber_length
    assert s["fiber_mass_mg"] == pytest.approx(m * 1e6)
    assert s["specific_work_J_per_kg"] == pytest.approx(s["work_mJ"] * 1e-3 / m)
    assert res.config.material.density == 1140.0


def test_the_straight_fiber_held_at_its_length_pushes_on_heating():
    # a free fiber's axial thermal strain is negative (α11 < 0): held at its length it is pulled
    res = tcpa.simulate(tcpa.Config.default().replace(**{
        "model.kind": "fiber", "fiber.layers": 4, "twist.surface_angle": 0.0, "loading.mode": "isometric",
        "loading.load": 0.0, "loading.T_end": 43.0, "loading.temperature_step": 20.0,
        "loading.load_increments": 1, "output.xdmf": False}))
    free = tcpa.simulate(tcpa.Config.default().replace(**{
        "model.kind": "fiber", "fiber.layers": 4, "twist.surface_angle": 0.0, "loading.load": 0.0,
        "loading.T_end": 43.0, "loading.temperature_step": 20.0, "loading.load_increments": 1,
        "output.xdmf": False}))
    eps_free = free.curve["axial_strain"].iloc[-1]
    assert eps_free < 0 and res.final("force") > 0
    # an untwisted fiber held against its free thermal strain: F = -E11 ε A (uniaxial), here
    # 0.27 % more: the clamped and the rigid end faces also hold the section's radial expansion
    E11 = res.model.fiber.E11(43.0)
    assert res.final("force") == pytest.approx(-E11 * eps_free * res.model.cross_section, rel=5e-3)
