"""Studies: shipped study files validate, bad ones fail with the field named, and a
coarse two-variant study runs in parallel, reports, and resumes after kill -9 without
recomputing its finished variant."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from tcpa.cli import main
from tcpa.config import ConfigError
from tcpa.studies import STUDIES, load_study, run_study, run_variant
from tcpa.studies.report import check_claims, contraction_at, first_contact, write_outputs
from tests.support import COARSE_COIL

def _coarse(T_end: float, T_end_long: float, *extra_variants: dict) -> str:
    """A two-variant chirality study of the coarse coil (heterochiral heated to T_end_long in
    finer steps), with any extra variants."""
    import tomli_w

    return tomli_w.dumps({
        "study": {"name": "mini", "title": "two coarse chirality variants", "claims": "chirality",
                  "y": "strain_initial"},
        "base": {**COARSE_COIL, "loading": {"load": 0.0, "T_end": T_end, "temperature_step": 10.0,
                                            "load_increments": 1}},
        "variant": [{"name": "homochiral", "twist": {"chirality": "homochiral"}},
                    {"name": "heterochiral", "twist": {"chirality": "heterochiral"},
                     "loading": {"T_end": T_end_long, "temperature_step": 2.0}},
                    *extra_variants]})


@pytest.mark.parametrize("name", STUDIES)
def test_shipped_studies_validate(name):
    s = load_study(name)
    assert s.name == name and s.variants


def test_show_prints_the_study(capsys):
    assert main(["study", "twist", "--show"]) == 0
    assert "[[variant]]" in capsys.readouterr().out


@pytest.mark.parametrize("text, message", [
    ('[study]\nname = "x"\n', "a study needs at least one [[variant]]"),
    ('[study]\nname = "x"\n[[variant]]\nname = "a"\n[[variant]]\nname = "a"\n', "must be unique"),
    ('[study]\nname = "x"\n[[variant]]\nname = "a"\ntwist = { surface_angle = 120.0 }\n',
     "variant a: twist.surface_angle = 120.0"),
    ('[study]\nname = "x"\n[base]\nmesh = { kind = "hex" }\n[[variant]]\nname = "a"\n', "variant a: mesh.kind"),
])
def test_bad_study_files_name_the_field(tmp_path, text, message):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_study(str(p))


def test_unknown_study_exits_2(capsys):
    assert main(["study", "nonsense"]) == 2
    assert "unknown study" in capsys.readouterr().err


def test_claim_checks_can_fail():
    out = check_claims("chirality", {"homochiral": -1.0, "heterochiral": 2.0}, {}, "strain_initial")
    assert [ok for _, ok, _ in out] == [False, False]
    out = check_claims("cte", {"reference": 10.0, "a": -1.0, "b": 5.0, "c": 7.0, "f": 10.2}, {}, "stroke_percent")
    assert all(ok for _, ok, _ in out)


def _curve(path, rows):
    path.mkdir(parents=True)
    lines = ["step,temperature,load,length,strain_loaded,strain_initial,stroke_percent,contact_force"]
    lines += [f"{st},{T},0,{10 * (1 + e)},{e},{e},,{f}" for st, T, e, f in rows]
    (path / "curve.csv").write_text("\n".join(lines) + "\n")


def test_report_compares_again_before_the_coils_close(tmp_path):
    """Closed coils all stop near their solid length: the report adds the claims at the last
    temperature at which no variant touches, interpolated between increments."""
    study = load_study("twist")
    curves = {  # a42 contracts less than a20 at T max (both closed) but more before they touch
        "a20": [(1, 23, 0.0, 0), (2, 40, -0.10, 0), (2, 60, -0.20, 0), (2, 80, -0.45, 0.1)],
        "a42": [(1, 23, 0.0, 0), (2, 40, -0.20, 0), (2, 50, -0.30, 0), (2, 60, -0.40, 0.2),
                (2, 80, -0.44, 0.5)],
    }
    for name, rows in curves.items():
        _curve(tmp_path / name, rows)
    rows = [dict(zip(["step", "temperature", "strain_initial", "contact_force"], map(str, r)))
            for r in curves["a42"]]
    assert first_contact(rows) == (50.0, 60.0)
    assert contraction_at(rows, "strain_initial", 45.0) == pytest.approx(25.0)
    write_outputs(study, tmp_path, {n: {"status": "done", "wall_s": 1.0} for n in curves}, 1.0)
    report = (tmp_path / "report.md").read_text()
    head, before = report.split("### Before any coil closes (at 50 °C")
    assert "| a42 | done | 1.0 | 80.0 | +44.0000 | 60.0 |" in head
    assert "**NOT REPRODUCED** — stroke grows with α_f: a20 +45.000 %, a42 +44.000 %" in head
    # at 50 °C: a20 15 % (between 40 and 60 °C), a42 30 %
    assert "**REPRODUCED** — stroke grows with α_f: a20 +15.000 %, a42 +30.000 %" in before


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
    text = _coarse(33.0, 33.0, {"name": "twin", "twist": {"chirality": "homochiral", "partitions": 5}})
    p.write_text(text)
    lines = []
    res = run_study(load_study(str(p)), tmp_path / "out", workers=2, log=lines.append)
    assert res["homochiral"]["status"] == "done" and res["heterochiral"]["status"] == "done"
    assert res["twin"]["status"] == "reused" and res["twin"]["from"] == "mini/homochiral"
    assert any("twin: reused" in m and "same config as mini/homochiral" in m for m in lines)
    root = tmp_path / "out" / "mini"
    assert (root / "twin" / "curve.csv").read_text() == (root / "homochiral" / "curve.csv").read_text()
    assert json.loads((root / "twin" / "summary.json").read_text())["completed"]


@pytest.mark.slow
def test_killed_study_resumes_without_recomputing_the_finished_variant(tmp_path):
    p = tmp_path / "mini.toml"
    p.write_text(_coarse(33.0, 200.0))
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
