"""Calibration: the rubbery moduli recovered from a noisy synthetic isometric curve made by tcpa
itself, within their reported uncertainty; a fit whose bounds exclude the truth says so; bad
calibration files refused in one line naming the file, row and field."""

import json

import numpy as np
import pytest

import tcpa
from tcpa.calibration import calibrate, load_calibration
from tcpa.cli import main
from tcpa.config import ConfigError

TRUE = {"material.E11_rubbery": 300.0, "material.G12_rubbery": 80.0}
CAL = """
[calibrate]
name = "rubbery"
parameters = {{ E11_rubbery = [{lo1}, {hi1}], G12_rubbery = [10.0, 500.0] }}
[[curve]]
file = "blocked.csv"
mode = "isometric"
geometry = {{ coil_diameter = 4.35, fiber_diameter = 1.0, pitch = 4.57 }}
loading = {{ prestrain = 0.0 }}
"""


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    cfg = tcpa.Config.default().replace(**{"model.kind": "periodic", "loading.mode": "isometric", "loading.load": 0.0,
                                           "output.xdmf": False}, **TRUE)
    heat = tcpa.simulate(cfg, keep_fields=False).curve.query("step == 2")
    y = heat["force"].to_numpy()
    noisy = y + 0.005 * np.ptp(y) * np.random.default_rng(7).standard_normal(len(y))
    (d / "blocked.csv").write_text("temperature (°C),force (N)\n"
                                   + "".join(f"{T:.6g},{v:.8g}\n" for T, v in zip(heat["temperature"], noisy)))
    return d


@pytest.mark.slow
def test_the_rubbery_moduli_are_recovered_within_their_uncertainty(measured, tmp_path):
    (measured / "cal.toml").write_text(CAL.format(lo1=100.0, hi1=1000.0))
    fit = calibrate(measured / "cal.toml", tmp_path / "out")
    assert fit["success"] and fit["status"] == "fitted"
    for key, true in TRUE.items():
        p = fit["parameters"][key.split(".")[1]]
        assert p["start"] != true and 0 < p["std"] < 0.1 * true
        assert abs(p["value"] - true) < 3.0 * p["std"], (key, p)
    for name in ("fit.json", "fit.png", "fitted.toml"):
        assert (tmp_path / "out" / name).exists()
    fitted = tcpa.Config.from_toml(tmp_path / "out" / "fitted.toml")  # ready to run
    assert fitted.material.E11_rubbery == pytest.approx(fit["parameters"]["E11_rubbery"]["value"])
    assert json.loads((tmp_path / "out" / "fit.json").read_text())["evaluations"] == fit["evaluations"]


@pytest.mark.slow
def test_a_fit_whose_bounds_exclude_the_truth_says_so(measured):
    text = CAL.format(lo1=100.0, hi1=200.0).replace("[[curve]]", "start = { E11_rubbery = 150.0 }\n[[curve]]")
    (measured / "cal.toml").write_text(text)
    fit = calibrate(measured / "cal.toml", max_nfev=25)
    assert not fit["success"]
    assert fit["parameters"]["E11_rubbery"]["at_bound"] and "E11_rubbery at its upper bound" in fit["status"]


@pytest.mark.slow
def test_a_fit_stopped_before_it_converges_says_so(measured):
    (measured / "cal.toml").write_text(CAL.format(lo1=100.0, hi1=1000.0))
    fit = calibrate(measured / "cal.toml", max_nfev=2)
    assert not fit["success"] and "no convergence in" in fit["status"]


@pytest.mark.parametrize("curve_csv, extra, where", [
    ("temperature (°C),stroke_percent\n23,0\n50,1\n", "", "needs the columns temperature and force"),
    ("temperature (°C),force (N)\n23,0\n23,1\n", "", "row 3: the temperature must increase"),
    ("temperature (°C),force (N)\n23,0\n50,x\n", "", "row 3: temperature and force must be numbers"),
    ("temperature (°C),force (N)\n23,0\n50,1\n", "nogeometry", "curve[0].geometry"),
    ("temperature (°C),force (N)\n23,0\n50,1\n", "badparam", "calibrate.parameters.E99"),
], ids=["missing column", "temperature not increasing", "not a number", "no geometry", "unknown parameter"])
def test_bad_calibration_files_are_refused_in_one_line(tmp_path, capsys, curve_csv, extra, where):
    (tmp_path / "blocked.csv").write_text(curve_csv)
    text = CAL.format(lo1=100.0, hi1=1000.0)
    if extra == "nogeometry":
        text = text.replace("geometry = { coil_diameter = 4.35, fiber_diameter = 1.0, pitch = 4.57 }\n", "")
    if extra == "badparam":
        text = text.replace("G12_rubbery = [10.0, 500.0]", "E99 = [1.0, 2.0]")
    (tmp_path / "cal.toml").write_text(text)
    with pytest.raises(ConfigError):
        load_calibration(tmp_path / "cal.toml")
    assert main(["calibrate", str(tmp_path / "cal.toml"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and where in err, err
    assert not (tmp_path / "out").exists()
