"""Studies on a real Dask cluster whose workers do not share the client's disk: a scheduler and
two workers started from the Dask CLI on 127.0.0.1, each worker in a mount namespace where the
client's output folder is an empty tmpfs of its own, so that nothing a worker writes there
reaches the client. The study must come back whole through Dask, equal to a local run, and
survive a worker killed mid-study."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import tomli_w

from tests.support import COARSE_COIL, assert_map_equals_local

pytestmark = pytest.mark.slow

UNSHARE = shutil.which("unshare")


def _namespaces_work() -> bool:
    if not UNSHARE:
        return False
    r = subprocess.run([UNSHARE, "-m", "sh", "-c", "mount -t tmpfs tmpfs /mnt && true"],
                       capture_output=True)
    return r.returncode == 0


needs_ns = pytest.mark.skipif(not _namespaces_work(), reason="mount namespaces (unshare -m) not permitted here")


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _study(path: Path, variants: list[dict], T_end: float = 43.0, step: float = 10.0) -> Path:
    path.write_text(tomli_w.dumps({
        "study": {"name": "mini", "title": "coarse chirality", "claims": "chirality", "y": "strain_initial"},
        "base": {**COARSE_COIL, "loading": {"load": 0.0, "T_end": T_end, "temperature_step": step,
                                            "load_increments": 1}},
        "variant": variants}))
    return path


class Cluster:
    """dask scheduler + n workers (CLI), the workers blind to `hidden`."""

    def __init__(self, tmp: Path, hidden: Path, n: int = 2):
        self.address = f"tcp://127.0.0.1:{_port()}"
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
        port = self.address.rsplit(":", 1)[1]
        self.scheduler = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", port,
             "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        self.workers = []
        hidden.mkdir(parents=True, exist_ok=True)
        for k in range(n):
            wdir = tmp / f"worker{k}"
            (wdir / "tmp").mkdir(parents=True)
            cmd = (f"mount -t tmpfs tmpfs {hidden} && cd {wdir} && exec {sys.executable} -m "
                   f"distributed.cli.dask_worker {self.address} --nworkers 1 --nthreads 1 "
                   f"--local-directory {wdir} --no-dashboard")
            self.workers.append(subprocess.Popen([UNSHARE, "-m", "sh", "-c", cmd], env={**env, "TMPDIR": str(wdir / "tmp")},
                                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(self.address, timeout="60s") as c:
            c.wait_for_workers(n, timeout=120)

    def close(self):
        for p in self.workers + [self.scheduler]:
            if p.poll() is None:
                p.kill()
            p.wait()


@needs_ns
def test_a_study_on_workers_without_the_clients_disk_equals_a_local_run(tmp_path):
    out = tmp_path / "out"
    cluster = Cluster(tmp_path, out)
    try:
        study = _study(tmp_path / "mini.toml", [{"name": "homochiral", "twist": {"chirality": "homochiral"}},
                                                {"name": "heterochiral", "twist": {"chirality": "heterochiral"}}])
        r = subprocess.run([sys.executable, "-m", "tcpa.cli", "study", str(study), "-o", str(out),
                            "--scheduler", cluster.address], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
        assert "MB back" in r.stderr
    finally:
        cluster.close()
    local = tmp_path / "local"
    r = subprocess.run([sys.executable, "-m", "tcpa.cli", "study", str(study), "-o", str(local), "--workers", "1"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    root, ref = out / "mini", local / "mini"
    for v in ("homochiral", "heterochiral"):
        for name in ("curve.csv", "summary.json", "config.resolved.toml", "fields.xdmf", "fields.h5",
                     "stroke.png", "checkpoint.npz"):
            assert (root / v / name).exists(), (v, name)
        assert (root / v / "curve.csv").read_text() == (ref / v / "curve.csv").read_text()
    assert (root / "study.csv").read_text() == (ref / "study.csv").read_text()
    assert len((root / "study.csv").read_text().splitlines()) > 2
    assert (root / "report.md").exists()


@needs_ns
def test_a_worker_killed_mid_study_costs_only_its_item(tmp_path):
    out = tmp_path / "out"
    cluster = Cluster(tmp_path, out)
    try:
        variants = [{"name": f"a{a}", "twist": {"surface_angle": float(a)}} for a in (20, 25, 30, 35)]
        study = _study(tmp_path / "mini.toml", variants, T_end=83.0, step=2.0)
        proc = subprocess.Popen([sys.executable, "-m", "tcpa.cli", "study", str(study), "-o", str(out),
                                 "--scheduler", cluster.address], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        root = out / "mini"
        deadline = time.time() + 300
        first = None
        while time.time() < deadline and first is None:
            done = [p for p in root.glob("a*/summary.json") if json.loads(p.read_text()).get("completed")]
            first = done[0] if done else None
            time.sleep(0.2)
        assert first is not None, "no variant finished"
        mtime = first.stat().st_mtime_ns
        cluster.workers[0].send_signal(signal.SIGKILL)  # the other items of that worker are lost
        log, _ = proc.communicate(timeout=600)
        assert proc.returncode == 0, log[-3000:]
    finally:
        cluster.close()
    for v in variants:
        s = json.loads((root / v["name"] / "summary.json").read_text())
        assert s["completed"], v
        assert sum(f"mini/{v['name']}: " in line for line in log.splitlines()) == 1, log
    assert first.stat().st_mtime_ns == mtime  # the finished item was not written again
    assert (root / "report.md").exists()


def test_an_unreachable_scheduler_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "tcpa.cli", "study", "chirality", "-o", str(out),
                        "--scheduler", f"tcp://127.0.0.1:{_port()}", "--connect-timeout", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("tcpa: error: --scheduler = ")
    assert "cannot be reached" in r.stderr
    assert not out.exists()


def test_a_scheduler_without_workers_is_one_line_and_writes_nothing(tmp_path):
    port = _port()
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(3)
        out = tmp_path / "out"
        r = subprocess.run([sys.executable, "-m", "tcpa.cli", "study", "chirality", "-o", str(out),
                            "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "3"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and "has no workers after 3 s" in r.stderr
        assert not out.exists()
    finally:
        sched.kill()
        sched.wait()


MAP = """
[map]
name = "mini-map"
measures = ["stroke_percent", "stiffness", "blocked_force"]
[base]
loading = { load = 0.1, T_end = 83.0, temperature_step = 5.0 }
[axes]
"twist.surface_angle" = [20.0, 30.0, 40.0]
spring_index = [3.5, 4.0, 4.5]
"""


@needs_ns
def test_a_map_on_workers_without_the_clients_disk_survives_a_killed_worker(tmp_path):
    out = tmp_path / "out"
    path = tmp_path / "map.toml"
    path.write_text(MAP)
    cluster = Cluster(tmp_path, out)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "tcpa.cli", "map", str(path), "-o", str(out),
                                 "--scheduler", cluster.address], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        cache = out / "mini-map" / "designs.jsonl"
        deadline = time.time() + 300
        while time.time() < deadline and not (cache.exists() and cache.read_text().count("\n") >= 1):
            time.sleep(0.1)
        assert cache.exists(), "no design finished"
        cluster.workers[0].send_signal(signal.SIGKILL)  # its running design is lost and run again
        log, _ = proc.communicate(timeout=600)
        assert proc.returncode == 0, log[-3000:]
    finally:
        cluster.close()
    lines = [json.loads(x) for x in cache.read_text().splitlines()]
    assert len(lines) == 9 and all(e["status"] == "done" for e in lines)  # each design once
    assert_map_equals_local(path, out / "mini-map", tmp_path / "local")
    assert (out / "mini-map" / "report.md").exists()
