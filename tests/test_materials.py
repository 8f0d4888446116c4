import math

import numpy as np
import pytest

from tcpa.config import Config, Material
from tcpa.materials import (Polynomial, Sigmoid, fiber_material, isotropic_compliance,
                            stiffness_from_compliance, thermal_strain)


def test_integral_thermal_strain_matches_design_at_122C():
    fib = fiber_material(Config())
    e = fib.thermal_strains(122.0, 23.0, "integral", 23.0)
    # DESIGN §3.1: -0.893 % axial, +2.588 % radial
    assert e[0] == pytest.approx(-0.00893, abs=5e-6)
    assert e[1] == pytest.approx(0.02588, abs=5e-6)
    assert e[2] == e[1]


def test_integral_is_antiderivative():
    a = Polynomial(-7.711e-9, -4.941e-7, -7.591e-6)
    T, h = 80.0, 1e-3
    d = (a.integral(23.0, T + h) - a.integral(23.0, T - h)) / (2 * h)
    assert d == pytest.approx(a(T), rel=1e-8)


def test_secant_convention():
    a = Polynomial(1e-8, 2e-7, 3e-5)
    eps = thermal_strain(a, 100.0, 23.0, "secant", 10.0)
    assert eps == pytest.approx(a(100.0) * 90.0 - a(23.0) * 13.0)
    assert thermal_strain(a, 23.0, 23.0, "secant", 10.0) == 0.0


def test_sigmoid_limits_and_midpoint():
    s = Sigmoid(2390.0, 250.0, 45.0, 0.1)
    assert s(-1e4) == pytest.approx(2390.0)
    assert s(1e4) == pytest.approx(250.0)
    assert s(45.0) == pytest.approx(0.5 * (2390 + 250))
    xi = 1 / (1 + math.exp(-0.1 * (80 - 45)))
    assert s(80.0) == pytest.approx((2390 - 250) * (1 - xi) + 250)


def test_stiffness_inverts_compliance_and_reproduces_engineering_constants():
    fib = fiber_material(Config())
    C = fib.stiffness(23.0)
    S = np.linalg.inv(C)
    assert 1 / S[0, 0] == pytest.approx(fib.E11(23.0))
    assert 1 / S[1, 1] == pytest.approx(fib.E22(23.0))
    assert 1 / S[5, 5] == pytest.approx(fib.G12(23.0))
    assert 1 / S[3, 3] == pytest.approx(fib.E22(23.0) / 2.8)
    assert -S[0, 1] / S[0, 0] == pytest.approx(0.4)
    assert np.allclose(C, C.T)


def test_non_positive_definite_refused():
    with pytest.raises(ValueError, match="positive definite"):
        stiffness_from_compliance(isotropic_compliance(100.0, 0.6))


@pytest.mark.parametrize("variant,expect", [
    ("mat1", ("iso", "a11", "a11")), ("mat2", ("iso", "a11", "a22")),
    ("mat3", ("aniso", "a11", "a11")), ("cte_a", ("aniso", "0", "0")),
    ("cte_b", ("aniso", "a11", "0")), ("cte_c", ("aniso", "0", "a22")),
    ("cte_d", ("aniso", "a22/2", "a22")), ("cte_e", ("aniso", "a11", "a11/2")),
])
def test_variants(variant, expect):
    ref = fiber_material(Config())
    fib = fiber_material(Config(material=Material(variant=variant)))
    T = 100.0
    vals = {"a11": ref.alpha11(T), "a22": ref.alpha22(T), "0": 0.0,
            "a22/2": 0.5 * ref.alpha22(T), "a11/2": 0.5 * ref.alpha11(T)}
    assert fib.alpha11(T) == pytest.approx(vals[expect[1]])
    assert fib.alpha22(T) == pytest.approx(vals[expect[2]])
    C = fib.stiffness(T)
    iso = np.allclose(C[0, 0], C[1, 1])
    assert iso == (expect[0] == "iso")


def test_cte_f_scales_stiffness_only():
    ref = fiber_material(Config())
    f = fiber_material(Config(material=Material(variant="cte_f")))
    assert np.allclose(f.stiffness(60.0), 10 * ref.stiffness(60.0))
    assert f.alpha22(60.0) == ref.alpha22(60.0)
