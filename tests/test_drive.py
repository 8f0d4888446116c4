"""The electrical drive: the lumped heat balance against its exact solutions (first-order heating
and cooling, the steady temperature of a current with R(T)), the energy balance, natural
convection's correlation, the quasi-static coupling to the model's curve (slow drives follow it,
a fast square wave is low-pass filtered as the first-order solution says), and bad input."""

import math

import numpy as np
import pytest

import tcpa
from tcpa.cli import main
from tcpa.config import ConfigError
from tcpa.heating import HeatBalance, drive, natural_convection, sweep

CELL = {"model.kind": "periodic", "output.xdmf": False}


def _cfg(**drive_changes):
    return tcpa.Config.default().replace(**CELL, **{f"drive.{k}": v for k, v in drive_changes.items()})


@pytest.fixture(scope="module")
def cell_result():
    return tcpa.simulate(tcpa.Config.default().replace(**CELL, **{"loading.cycle": True}), keep_fields=False)


def test_constant_power_heats_and_cools_as_the_first_order_solution():
    hb = HeatBalance.from_config(_cfg(source="power", waveform="step", amplitude=0.1, convection=12.0,
                                      emissivity=0.0, duration=400.0, t_off=200.0))
    t, T, E, Qc, Qr = hb.integrate(400.0, dt_out=0.5)
    hA = 12.0 * hb.area
    tau = hb.capacity / hA
    assert hb.time_constant() == pytest.approx(tau, rel=1e-9)
    on = t <= 200.0
    exact_on = hb.T_inf + 0.1 / hA * (1.0 - np.exp(-t[on] / tau))
    assert np.abs(T[on] - exact_on).max() < 1e-6 * np.abs(exact_on).max()
    T_off = hb.T_inf + 0.1 / hA * (1.0 - math.exp(-200.0 / tau))
    exact_off = hb.T_inf + (T_off - hb.T_inf) * np.exp(-(t[~on] - 200.0) / tau)
    assert np.abs(T[~on] - exact_off).max() < 1e-6 * np.abs(exact_off).max()
    assert Qr[-1] == 0.0


def test_the_energy_balance_closes_with_natural_convection_radiation_and_r_of_t():
    hb = HeatBalance.from_config(_cfg(source="current", waveform="square", amplitude=0.15, frequency=0.03,
                                      beta=0.004, emissivity=0.9, duration=120.0))
    t, T, E, Qc, Qr = hb.integrate(120.0)
    stored = hb.capacity * (T[-1] - T[0])
    assert E[-1] > 0 and Qr[-1] > 0 and Qc[-1] > 0
    assert abs(E[-1] - stored - Qc[-1] - Qr[-1]) < 1e-6 * E[-1]


def test_a_constant_current_settles_at_the_root_of_the_power_balance():
    I, R0, beta, h = 0.2, 10.0, 0.004, 15.0
    hb = HeatBalance.from_config(_cfg(source="current", waveform="constant", amplitude=I, R0=R0, beta=beta,
                                      convection=h))
    hA, T0, Tinf = h * hb.area, hb.T_R, hb.T_inf
    exact = (I * I * R0 * (1 - beta * T0) + hA * Tinf) / (hA - I * I * R0 * beta)  # I²R(T) = hA (T − T∞)
    assert hb.steady() == pytest.approx(exact, rel=1e-10)
    t, T, *_ = hb.integrate(30.0 * hb.time_constant(exact))
    assert T[-1] == pytest.approx(exact, rel=1e-6)


def test_natural_convection_is_churchill_and_chus():
    # a horizontal 10 mm cylinder at 80 °C in air at 20 °C: film 323 K, Ra = gβΔT D³/(να) ≈ 6.2e3
    h = natural_convection(80.0, 20.0, 0.010, 0.1, "horizontal")
    Tf = 323.15
    nu = 15.89e-6 + (20.92e-6 - 15.89e-6) * (Tf - 300) / 50
    alpha = 22.5e-6 + (29.9e-6 - 22.5e-6) * (Tf - 300) / 50
    k = 26.3e-3 + (30.0e-3 - 26.3e-3) * (Tf - 300) / 50
    Pr = 0.707 + (0.700 - 0.707) * (Tf - 300) / 50
    Ra = 9.80665 / Tf * 60.0 * 0.010 ** 3 / (nu * alpha)
    Nu = (0.60 + 0.387 * Ra ** (1 / 6) / (1 + (0.559 / Pr) ** (9 / 16)) ** (8 / 27)) ** 2
    assert h == pytest.approx(Nu * k / 0.010, rel=1e-12)
    assert 5.0 < h < 15.0  # the textbook range for a centimetre cylinder
    assert natural_convection(80.0, 20.0, 0.010, 0.1, "vertical") < h  # a tall surface: a thicker layer


def test_a_slow_drive_follows_the_models_curve_and_a_fast_one_is_low_pass_filtered(cell_result):
    h = 15.0
    slow = drive(_cfg(source="power", waveform="square", amplitude=0.15, convection=h, frequency=1e-4,
                      duration=2e4), result=cell_result)
    resp, hb = slow.response, slow.balance
    T, y = slow.table["temperature"].to_numpy(), slow.table["stroke_percent"].to_numpy()
    assert np.array_equal(y, resp.at(T))  # quasi-static: the curve at each instant's temperature
    T_ss = hb.steady()
    assert T.max() == pytest.approx(T_ss, rel=1e-6)  # the half period is ~50 time constants
    curve = np.interp(T_ss, resp.heat_T, resp.heat_y)
    assert y[np.argmax(T)] == pytest.approx(curve, rel=1e-6)
    f, tau = 0.05, hb.time_constant()
    fast = drive(_cfg(source="power", waveform="square", amplitude=0.15, convection=h, frequency=f,
                      duration=math.ceil(12 * tau * f) / f), result=cell_result)
    Tf = fast.table["temperature"].to_numpy()
    last = fast.table["time"].to_numpy() >= fast.table["time"].iloc[-1] - 1 / f - 1e-9
    # first order, 50 % square wave: peak-to-peak (P / hA) tanh(1 / (4 f τ)) in the periodic state
    expected = 0.15 / (h * hb.area) * math.tanh(1.0 / (4.0 * f * tau))
    assert Tf[last].max() - Tf[last].min() == pytest.approx(expected, rel=1e-3)
    assert fast.summary["stroke_amplitude_percent"] < 0.5 * abs(y.max() - y.min())


def test_the_sweep_falls_with_frequency_past_its_minus_3db_point(cell_result):
    cfg = _cfg(source="power", amplitude=0.12, convection=15.0, sweep_range=[0.001, 0.1], sweep_points=5)
    tab, f3 = sweep(cfg, cell_result)
    assert list(tab["frequency"]) == pytest.approx(list(np.geomspace(0.001, 0.1, 5)))
    assert (np.diff(tab["temperature_amplitude"]) < 0).all()
    assert 0.001 < f3 < 0.1


@pytest.mark.parametrize("key, value, field", [
    ("R0", -1.0, "drive.R0"), ("duty", 1.0, "drive.duty"), ("duty", 0.0, "drive.duty"),
    ("table", [[0.0, 1.0], [5.0, 0.0], [5.0, 1.0]], "drive.table = .*entry 2: 5 after 5"),
    ("convection", "forced", "drive.convection"), ("source", "battery", "drive.source"),
    ("emissivity", 1.5, "drive.emissivity")])
def test_bad_drive_values_are_refused_naming_the_field(key, value, field):
    with pytest.raises(ConfigError, match=field if ".*" in field else field.replace("[", r"\[").replace("]", r"\]")):
        _cfg(**{key: value})


def test_a_table_waveform_needs_its_table():
    with pytest.raises(ConfigError, match="drive.table"):
        _cfg(waveform="table")


def test_tcpa_drive_writes_its_files(tmp_path, capsys):
    cfg = tmp_path / "d.toml"
    cfg.write_text('[model]\nkind = "periodic"\n[loading]\nT_end = 90.0\n'
                   '[drive]\nsource = "current"\namplitude = 0.1\nwaveform = "step"\nduration = 120.0\n')
    assert main(["drive", str(cfg), "-o", str(tmp_path / "out"), "-q"]) == 0
    out = tmp_path / "out"
    import pandas as pd

    t = pd.read_csv(out / "drive.csv")
    for col in ("time", "temperature", "power", "stroke_percent", "work_rate"):
        assert col in t, col
    assert (out / "drive.png").exists() and (out / "drive.json").exists()
    import json

    s = json.loads((out / "drive.json").read_text())
    assert s["t90_heating_s"] > 0 and s["t90_cooling_s"] > 0 and abs(s["energy_balance_error_J"]) < 1e-9
    bad = tmp_path / "f.toml"
    bad.write_text('[model]\nkind = "fiber"\n')
    assert main(["drive", str(bad), "-o", str(tmp_path / "no")]) == 2
    assert "tcpa: error: model.kind = 'fiber'" in capsys.readouterr().err


def test_a_held_muscle_is_driven_to_a_force():
    cfg = tcpa.Config.default().replace(**CELL, **{"loading.mode": "isometric", "loading.load": 0.0,
                                                   "drive.amplitude": 0.2})
    r = drive(cfg)
    assert "force" in r.table and "stroke_percent" not in r.table
    assert r.summary["force_amplitude_N"] > 0 and r.summary["work_out_mJ"] == 0.0
    assert np.array_equal(r.table["force"].to_numpy(), r.response.at(r.table["temperature"].to_numpy()))
