"""Studies run end to end on the coarse coil: two variants in parallel with their report, a
variant over its time budget, variants of the same config run once, and a study killed and
resumed without recomputing its finished variant."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from tcpa.studies import load_study, run_study, run_variant
from tests.support import COARSE_COIL


def _coarse(T_end: float, T_end_long: float, *extra_variants: dict, step_long: float = 2.0) -> str:
    """A two-variant chirality study of the coarse coil (heterochiral heated to T_end_long in
    finer steps), with any extra variants."""
    import tomli_w

    return tomli_w.dumps({
        "study": {"name": "mini", "title": "two coarse chirality variants", "claims": "chirality",
                  "y": "strain_initial"},
        "base": {**COARSE_COIL, "loading": {"load": 0.0, "T_end": T_end, "temperature_step": 10.0,
                                            "load_increments": 1},
                 "output": {"render": False}},  # the timing of the kill test leaves no room for it
        "variant": [{"name": "homochiral", "twist": {"chirality": "homochiral"}},
                    {"name": "heterochiral", "twist": {"chirality": "heterochiral"},
                     "loading": {"T_end": T_end_long, "temperature_step": step_long}},
                    *extra_variants]})



@pytest.mark.slow
def test_two_variant_study_runs_in_parallel_and_reports(tmp_path):
    p = tmp_path / "mini.toml"
    p.write_text(_coarse(43.0, 43.0))
    res = run_study(load_study(str(p)), tmp_path / "out", workers=2, log=lambda m: None)
    assert {r["status"] for r in res.values()} == {"done"}
    root = tmp_path / "out" / "mini"
    for f in ("study.csv", "study.png", "report.md", "homochiral/curve.csv", "heterochiral/summary.json"):
        assert (root / f).exists(), f
    report = (root / "report.md").read_text()
    assert "## The paper's claims" in report
    assert report.count("REPRODUCED") == 2  # both claims were checked, whatever their outcome
    # a second run reuses both variants
    res = run_study(load_study(str(p)), tmp_path / "out", workers=2, log=lambda m: None)
    assert {r["status"] for r in res.values()} == {"reused"}


def test_a_variant_over_its_time_budget_stops_as_failed_and_resumes(tmp_path):
    """--variant-timeout: a run past its budget stops at its next increment attempt, reported as
    failed with its converged increments kept; run again without the budget it finishes."""
    doc = {"geometry": {"turns": 0.5}, "mesh": {"per_turn": 8},
           "loading": {"load": 0.0, "T_end": 43.0, "temperature_step": 10.0, "load_increments": 1},
           "output": {"xdmf": False, "plot": False}}
    res = run_variant(doc, str(tmp_path / "v"), budget_s=1e-9)
    assert res["status"] == "failed" and "time budget" in res["error"], res
    res = run_variant(doc, str(tmp_path / "v"))
    assert res["status"] in ("done", "resumed"), res
    assert res["summary"]["completed"]


def test_variants_of_the_same_config_run_once(tmp_path):
    # 'twin' differs from 'homochiral' only in spelling out the default chirality: same resolved
    # config, so it is copied from it, not computed again
    p = tmp_path / "mini.toml"
    text = _coarse(33.0, 33.0, {"name": "twin", "twist": {"chirality": "homochiral", "partitions": 5}},
                   {"name": "mat4", "material": {"variant": "mat4"}})
    p.write_text(text)
    lines = []
    res = run_study(load_study(str(p)), tmp_path / "out", workers=2, log=lines.append)
    assert res["homochiral"]["status"] == "done" and res["heterochiral"]["status"] == "done"
    assert res["twin"]["status"] == "reused" and res["twin"]["from"] == "mini/homochiral"
    assert any("twin: reused" in m and "same config as mini/homochiral" in m for m in lines)
    root = tmp_path / "out" / "mini"
    assert (root / "twin" / "curve.csv").read_text() == (root / "homochiral" / "curve.csv").read_text()
    assert json.loads((root / "twin" / "summary.json").read_text())["completed"]
    # the paper's Mat-4 is the reference law under another name: copied too
    assert res["mat4"]["status"] == "reused" and res["mat4"]["from"] == "mini/homochiral"


@pytest.mark.slow
def test_killed_study_resumes_without_recomputing_the_finished_variant(tmp_path):
    p = tmp_path / "mini.toml"
    # the long variant runs long enough (~350 increments) that it is still under way when the
    # study is killed, even with the kernels compiling first in a fresh checkout
    p.write_text(_coarse(33.0, 200.0, step_long=0.5))
    root = tmp_path / "out" / "mini"
    cmd = [sys.executable, "-m", "tcpa.cli", "study", str(p), "-o", str(tmp_path / "out"), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    done = root / "homochiral" / "summary.json"
    deadline = time.time() + 240
    while time.time() < deadline and not (done.exists() and json.loads(done.read_text())["completed"]):
        time.sleep(0.5)
    assert done.exists(), proc.communicate(timeout=5)[0] if proc.poll() is not None else "timeout"
    time.sleep(3.0)  # the long variant is under way
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (root / "report.md").exists()
    mtime = done.stat().st_mtime_ns
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "mini/homochiral: reused" in out.stderr
    assert done.stat().st_mtime_ns == mtime
    assert (root / "report.md").exists()
    assert json.loads((root / "heterochiral" / "summary.json").read_text())["completed"]
