"""The material check against a point-by-point scan of its temperature grid."""

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tcpa.config import Config, ConfigError, Core, Loading, Material
from tcpa.config.validation import check_material
from tcpa.materials import fiber_material


def _scan(cfg) -> str | None:
    """The check by its definition: every 1 °C from T0 to T_end, T_end, Tg ∓ 1000 °C in turn."""
    fib = fiber_material(cfg)
    lo, hi = sorted((cfg.loading.T0, cfg.loading.T_end))
    for T in list(np.arange(lo, hi, 1.0)) + [hi, fib.E11.Tg - 1e3, fib.E11.Tg + 1e3]:
        try:
            fib.stiffness(float(T))
        except ValueError as exc:
            return (f"material = 'nu12={fib.nu12:g}, nu23={fib.nu23:g} at T={T:.0f} °C': elastic "
                    f"constants must give a positive-definite stiffness ({exc})")
    return None


def _checked(cfg) -> str | None:
    try:
        check_material(cfg)
    except ConfigError as exc:
        return str(exc)
    return None


_modulus = st.floats(10.0, 5000.0)


@settings(max_examples=200, deadline=None)
@given(nu12=st.floats(0.05, 0.49), nu23=st.floats(-0.9, 0.99), E=st.lists(_modulus, min_size=4, max_size=4),
       Tg=st.floats(-50.0, 150.0), rate=st.floats(0.01, 1.0), T0=st.floats(-100.0, 150.0),
       width=st.floats(-170.0, 200.0).filter(lambda w: abs(w) > 1e-3),
       variant=st.sampled_from(["reference", "mat1"]))
def test_material_check_equals_the_grid_scan(nu12, nu23, E, Tg, rate, T0, width, variant):
    material = Material(variant=variant, nu12=nu12, nu23=nu23, E11_glassy=E[0], E11_rubbery=E[1],
                        E22_glassy=E[2], E22_rubbery=E[3], Tg=Tg, sigmoid_rate=rate)
    cfg = SimpleNamespace(material=material, loading=Loading(T0=T0, T_end=T0 + width), core=Core())
    assert _checked(cfg) == _scan(cfg)


def test_material_check_finds_a_failure_inside_the_range():
    # E22/E11 grows on heating through Tg, past (1 - ν23) / (2 ν12²) = 1.48 from 83 °C on
    m = Material(nu12=0.45, nu23=0.4, E11_glassy=2000.0, E11_rubbery=300.0, E22_glassy=600.0,
                 E22_rubbery=500.0)
    cfg = SimpleNamespace(material=m, loading=Loading(), core=Core())
    assert " at T=83 °C" in _checked(cfg) and _checked(cfg) == _scan(cfg)


def test_material_check_cost_is_independent_of_the_range():
    cfg = Config.default().replace(**{"loading.T_end": 1e12})  # the scan would take 1e12 steps
    assert cfg.loading.T_end == 1e12
    with pytest.raises(ConfigError, match="positive-definite"):
        Config.default().replace(**{"loading.T_end": 1e12, "material.nu12": 0.45, "material.nu23": 0.9})
