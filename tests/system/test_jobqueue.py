"""Studies and maps on a batch queue through dask-jobqueue: a stand-in `sbatch` on PATH runs
each job script dask-jobqueue writes (its `#SBATCH` lines are comments to bash) as a process
group of its own and prints SLURM's "Submitted batch job <id>"; `scancel` kills that group. So
the real SLURMCluster, its job script and its adaptive scaling run, with workers that are
separate processes started from the job script. And the bad inputs: no submit command, no cores
or memory for a job, queue options without --cluster: one line each, exit 2, nothing written."""

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w

from tests.support import COARSE_COIL, assert_map_equals_local
from tcpa.cli import main

pytest.importorskip("dask_jobqueue")

SMALL_MAP = ('[map]\nname = "{}"\nmeasures = ["stroke_percent", "stiffness"]\n'
             '[base]\nloading = {{ load = 0.1, T_end = 43.0, temperature_step = 10.0 }}\n'
             '[axes]\n"twist.surface_angle" = [20.0, 40.0]\nspring_index = [3.5, 4.5]\n')

SBATCH = """#!/bin/bash
# stand-in for SLURM's sbatch: the job script runs now, in a process group of its own
cp "${@: -1}" "$FAKE_SLURM_LOG/job-$$.sh"  # dask-jobqueue removes its file when sbatch returns
setsid bash "$FAKE_SLURM_LOG/job-$$.sh" > "$FAKE_SLURM_LOG/job-$$.log" 2>&1 < /dev/null &
echo "Submitted batch job $!"
"""
SCANCEL = """#!/bin/bash
for id in "$@"; do kill -TERM -- "-$id" 2>/dev/null; done
exit 0
"""


def _fake_slurm(tmp: Path) -> dict:
    bin_dir, logs = tmp / "bin", tmp / "slurm-logs"
    bin_dir.mkdir()
    logs.mkdir()
    for name, text in (("sbatch", SBATCH), ("scancel", SCANCEL), ("squeue", "#!/bin/bash\nexit 0\n")):
        p = bin_dir / name
        p.write_text(text)
        p.chmod(p.stat().st_mode | stat.S_IEXEC)
    return {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}", "FAKE_SLURM_LOG": str(logs),
            "DASK_DISTRIBUTED__SCHEDULER__WORK_STEALING": "False"}


def _study(path: Path) -> Path:
    path.write_text(tomli_w.dumps({
        "study": {"name": "queued", "title": "coarse chirality", "claims": "chirality", "y": "strain_initial"},
        "base": {**COARSE_COIL, "loading": {"load": 0.0, "T_end": 43.0, "temperature_step": 10.0,
                                            "load_increments": 1}},
        "variant": [{"name": "homochiral", "twist": {"chirality": "homochiral"}},
                    {"name": "heterochiral", "twist": {"chirality": "heterochiral"}}]}))
    return path


@pytest.mark.slow
def test_a_study_and_a_map_run_as_slurm_jobs_equal_local_runs(tmp_path):
    env = _fake_slurm(tmp_path)
    study = _study(tmp_path / "queued.toml")
    queue = ["--cluster", "slurm", "--cores", "1", "--memory", "2GB", "--walltime", "00:10:00", "--jobs", "2",
             "--interface", "lo", "--connect-timeout", "120"]
    r = subprocess.run([sys.executable, "-m", "tcpa.cli", "study", str(study), "-o", str(tmp_path / "q"), *queue],
                       capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    jobs = list((tmp_path / "slurm-logs").glob("job-*.log"))
    assert jobs, "no job was submitted"
    local = subprocess.run([sys.executable, "-m", "tcpa.cli", "study", str(study), "-o", str(tmp_path / "l"),
                            "--workers", "1"], capture_output=True, text=True, timeout=600)
    assert local.returncode == 0, local.stderr[-3000:]
    for v in ("homochiral", "heterochiral"):
        assert (tmp_path / "q/queued" / v / "curve.csv").read_text() == \
            (tmp_path / "l/queued" / v / "curve.csv").read_text()
    m = tmp_path / "m.toml"
    m.write_text(SMALL_MAP.format("qmap"))
    r = subprocess.run([sys.executable, "-m", "tcpa.cli", "map", str(m), "-o", str(tmp_path / "qm"), *queue],
                       capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert_map_equals_local(m, tmp_path / "qm/qmap", tmp_path / "lm")


@pytest.mark.parametrize("args, env_change, expect", [
    (["--cluster", "slurm", "--cores", "1", "--memory", "2GB"], {"PATH": "/nonexistent"},
     "--cluster = 'slurm': 'sbatch' is not on PATH"),
    (["--cluster", "pbs", "--cores", "1", "--memory", "2GB"], {"PATH": "/nonexistent"},
     "--cluster = 'pbs': 'qsub' is not on PATH"),
    (["--cluster", "slurm", "--memory", "2GB"], {}, "--cores = None: --cluster slurm needs the cores of a job"),
    (["--cluster", "slurm", "--cores", "1"], {}, "--memory = None: --cluster slurm needs the memory of a job"),
    (["--cores", "4"], {}, "--cores = 4: only with --cluster slurm|pbs"),
    (["--cluster", "slurm", "--cores", "1", "--memory", "2GB", "--scheduler", "tcp://127.0.0.1:1"], {},
     "--cluster = 'slurm': not together with --scheduler"),
    (["--cluster", "slurm", "--cores", "1", "--memory", "lots"], {},
     "--cluster = 'slurm': the dask-jobqueue configuration is invalid"),
], ids=["no sbatch", "no qsub", "no cores", "no memory", "cores without cluster", "with a scheduler",
        "invalid memory"])
def test_bad_queue_options_are_one_line_and_write_nothing(tmp_path, monkeypatch, capsys, args, env_change, expect):
    env = _fake_slurm(tmp_path)
    for k, v in {**env, **env_change}.items():
        monkeypatch.setenv(k, v)
    study = _study(tmp_path / "queued.toml")
    for command in (["study", str(study)], ["map", "twist-index"]):
        out = tmp_path / "out"
        assert main([*command, "-o", str(out), *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"tcpa: error: {expect}"), err
        assert not out.exists()


def _slurm_up() -> bool:
    import shutil

    if shutil.which("sinfo") is None or shutil.which("sbatch") is None:
        return False
    r = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=30)
    return r.returncode == 0 and any(s in r.stdout for s in ("idle", "mix", "alloc"))


@pytest.mark.slow
def test_a_map_runs_on_a_real_single_node_slurm(tmp_path):
    # CI starts one (.ci/slurm-up) and sets TCPA_REQUIRE_SLURM=1: there a missing SLURM fails
    if not _slurm_up():
        if os.environ.get("TCPA_REQUIRE_SLURM") == "1":
            pytest.fail("TCPA_REQUIRE_SLURM=1 but no SLURM node answers sinfo (see .ci/slurm-up)")
        pytest.skip("no SLURM here (sinfo does not answer with an idle node)")
    m = tmp_path / "m.toml"
    m.write_text(SMALL_MAP.format("slurm-map"))
    r = subprocess.run([sys.executable, "-m", "tcpa.cli", "map", str(m), "-o", str(tmp_path / "s"),
                        "--cluster", "slurm", "--cores", "1", "--memory", "2GB", "--walltime", "00:10:00",
                        "--jobs", "2", "--connect-timeout", "180"],
                       capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert list(tmp_path.glob("slurm-*.out")), "no SLURM job ran"  # the jobs' own output files
    assert_map_equals_local(m, tmp_path / "s/slurm-map", tmp_path / "l")
