import csv
import json
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from tcpa.cli import main
from tcpa.config import load_config
from tcpa.results import CONTACT_COLUMNS, CURVE_COLUMNS
from tests.support import coarse_toml

COARSE = coarse_toml(T_end=60.0, temperature_step=20.0, load_increments=1)

COARSE_HEX27 = COARSE.replace('integration = "reduced"', 'integration = "full"\nelement = "hex27"')
assert COARSE_HEX27 != COARSE


@pytest.mark.slow
def test_run_writes_every_file_and_each_parses(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(COARSE)
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out), "-q"]) == 0
    rows = list(csv.DictReader(open(out / "curve.csv")))
    assert list(rows[0]) == CURVE_COLUMNS + CONTACT_COLUMNS  # contact is on by default
    assert all(float(r["contact_force"]) == 0.0 and r["contact_points"] == "0" for r in rows)
    assert [r["step"] for r in rows] == ["1", "2", "2"]
    assert [float(r["temperature"]) for r in rows] == [23.0, 43.0, 60.0]
    assert float(rows[0]["stroke_percent"]) == 0.0
    for r in rows:
        float(r["strain_loaded"]), float(r["length"]), int(r["newton_iterations"])
    s = json.load(open(out / "summary.json"))
    assert s["completed"] and s["mesh"]["dof"] > 0 and "assembly" in s["timings_s"]
    assert 0.0 < s["timings_s"]["contact"] < s["timings_s"]["total"]  # contact is on by default
    assert s["final"]["stroke_percent"] == pytest.approx(float(rows[-1]["stroke_percent"]))
    assert (out / "stroke.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    resolved = load_config(out / "config.resolved.toml")
    assert resolved.geometry.turns == 0.5 and resolved.material.E11_glassy == 2390.0
    # XDMF: XML whose every HDF5 reference exists with the declared shape
    root = ET.parse(out / "fields.xdmf").getroot()
    grids = root.findall(".//Grid[@GridType='Uniform']")
    assert len(grids) == 3
    with h5py.File(out / "fields.h5") as h5:
        for item in root.iter("DataItem"):
            fname, path = item.text.split(":")
            assert fname == "fields.h5"
            shape = tuple(int(x) for x in item.get("Dimensions").split())
            assert h5[path].shape == shape
        u = h5["step_2/displacement"][...]
        assert np.isfinite(u).all() and np.abs(u).max() > 0
        assert set(np.unique(h5["mesh/annulus"][...])) == {1, 2, 3, 4, 5}


def test_config_default_prints_toml():
    out = subprocess.run([sys.executable, "-m", "tcpa.cli", "config", "--default"],
                         capture_output=True, text=True, check=True).stdout
    assert tomllib.loads(out)["geometry"]["pitch"] == 4.57


def test_bad_config_exits_2_with_one_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[geometry]\npitch = -2\n")
    r = subprocess.run([sys.executable, "-m", "tcpa.cli", "run", str(p), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0
    assert "geometry.pitch" in r.stderr and "-2" in r.stderr


def test_temperature_outside_cte_data_is_a_warning_not_an_error(tmp_path):
    from tcpa.config import config_from_dict, config_warnings

    cfg = config_from_dict({"loading": {"T_end": 140.0}})
    (w,) = config_warnings(cfg)
    assert "loading.T_end = 140 °C" in w and "extrapolated" in w
    assert config_warnings(config_from_dict({"loading": {"T_end": 90.0}})) == []


def test_export_inp_refuses_hex27_before_building(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(COARSE_HEX27)
    assert main(["export-inp", str(cfg), "-o", str(tmp_path / "m.inp")]) == 2
    err = capsys.readouterr().err
    assert "mesh.element = 'hex27'" in err and "CalculiX has no 27-node" in err
    assert not (tmp_path / "m.inp").exists()


@pytest.mark.slow
def test_hex27_run_writes_its_elements_to_xdmf(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(COARSE_HEX27.replace("T_end = 60.0", "T_end = 43.0"))
    out = tmp_path / "out"
    assert main(["run", str(cfg), "-o", str(out), "-q"]) == 0
    s = json.load(open(out / "summary.json"))
    assert s["mesh"]["elements_by_type"] == {"wedge18": 8 * 4, "hexahedron27": 8 * 4 * 4}
    with h5py.File(out / "fields.h5") as h5:
        topo = h5["mesh/topology"][...]
    # the mixed topology: per cell its XDMF code (0x29 Wedge_18, 0x32 Hexahedron_27) and nodes
    codes, k = [], 0
    while k < len(topo):
        codes.append(int(topo[k]))
        k += 1 + {0x29: 18, 0x32: 27}[int(topo[k])]
    assert k == len(topo) and codes.count(0x29) == 32 and codes.count(0x32) == 128
