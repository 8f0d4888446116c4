"""Divergence, interruption and determinism: converged increments are never lost."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from tcpa.cli import main
from tests.support import coarse_toml

COARSE = coarse_toml("[output]\nplot = false\n", T_end=83.0, temperature_step=10.0, load_increments=2)


def _curve(path):
    return list(csv.DictReader(open(path)))


def _write(tmp_path, text=COARSE, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.slow
def test_divergence_exits_3_and_keeps_converged_increments(tmp_path, capsys):
    # free actuation: the load step converges at once; a two-iteration Newton budget cannot
    # follow the first heating increment, even halved
    cfg = _write(tmp_path, coarse_toml("[output]\nplot = false\n[solver]\nmax_iterations = 2\nmax_cutbacks = 1\n",
                                       T_end=83.0, temperature_step=10.0, load_increments=2, load=0.0))
    out = tmp_path / "out"
    code = main(["run", str(cfg), "-o", str(out), "-q"])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "step 2, increment to T = 28" in err and "last residual" in err
    rows = _curve(out / "curve.csv")
    summary = json.load(open(out / "summary.json"))
    assert not summary["completed"] and summary["failure"]
    assert len(rows) == summary["increments"] == 2  # the two converged load increments
    # every converged increment is also in the field file
    import xml.etree.ElementTree as ET

    grids = ET.parse(out / "fields.xdmf").getroot().findall(".//Grid[@GridType='Uniform']")
    assert len(grids) == len(rows)


@pytest.mark.slow
def test_kill_9_then_resume_gives_the_uninterrupted_numbers(tmp_path):
    cfg = _write(tmp_path)
    ref = tmp_path / "ref"
    assert main(["run", str(cfg), "-o", str(ref), "-q"]) == 0
    full = _curve(ref / "curve.csv")
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "tcpa.cli", "run", str(cfg), "-o", str(out), "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline:
        if (out / "curve.csv").exists() and len(_curve(out / "curve.csv")) >= 4:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = _curve(out / "curve.csv")
    assert 4 <= len(partial) < len(full), "the kill must interrupt the run"
    assert main(["run", str(cfg), "-o", str(out), "-q", "--resume"]) == 0
    resumed = _curve(out / "curve.csv")
    assert [r["temperature"] for r in resumed] == [r["temperature"] for r in full]
    for a, b in zip(resumed, full):
        assert float(a["length"]) == pytest.approx(float(b["length"]), rel=1e-12, abs=1e-12)


@pytest.mark.slow
def test_sigterm_ends_cleanly_with_what_it_has(tmp_path):
    cfg = _write(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "tcpa.cli", "run", str(cfg), "-o", str(out), "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline:
        if (out / "curve.csv").exists() and len(_curve(out / "curve.csv")) >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert "interrupted" in err and "Traceback" not in err
    summary = json.load(open(out / "summary.json"))
    assert not summary["completed"]
    assert summary["increments"] == len(_curve(out / "curve.csv")) >= 3


@pytest.mark.slow
def test_same_config_same_numbers(tmp_path):
    cfg = _write(tmp_path, coarse_toml("[output]\nplot = false\n", T_end=43.0, temperature_step=10.0,
                                       load_increments=2))
    runs = []
    for name in ("a", "b"):
        assert main(["run", str(cfg), "-o", str(tmp_path / name), "-q"]) == 0
        runs.append(_curve(tmp_path / name / "curve.csv"))
    assert runs[0] == runs[1]
    versions = json.load(open(tmp_path / "a" / "summary.json"))["versions"]
    assert {"tcpa", "numpy", "scipy", "numba"} <= set(versions)
