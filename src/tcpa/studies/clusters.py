"""The Dask cluster a study, map or design search runs on (docs/studies.md, "Clusters"): a local
cluster sized to the machine, an existing scheduler, or a SLURM / PBS queue through
dask-jobqueue. Every way is checked before anything is written, with one line naming what is
wrong (ConfigError): an unreachable scheduler, one without workers after the timeout, workers
that run another tcpa, a queue whose submit command is missing, a dask-jobqueue configuration
that lacks the cores or memory of a job or that dask-jobqueue refuses."""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass

from ..config import ConfigError

__all__ = ["JOBQUEUE_KINDS", "JobQueue", "connect_cluster"]

#: --cluster choices: dask-jobqueue's class and the queue's submit command
JOBQUEUE_KINDS = {"slurm": ("SLURMCluster", "sbatch"), "pbs": ("PBSCluster", "qsub")}
_THREADS_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


@dataclass(frozen=True)
class JobQueue:
    """A batch queue's cluster (dask-jobqueue): what is not given here comes from its
    configuration (`jobqueue.<kind>` in ~/.config/dask/jobqueue.yaml or DASK_JOBQUEUE__*). Each
    job runs one single-threaded worker per core; the cluster adapts between one job and `jobs`
    as work waits."""

    kind: str  #: 'slurm' or 'pbs'
    cores: int | None = None  #: cores per job
    memory: str | None = None  #: memory per job, e.g. '8GB'
    walltime: str | None = None  #: e.g. '01:00:00'
    jobs: int = 4  #: at most this many jobs at once
    queue: str | None = None  #: partition (SLURM) or queue (PBS)
    account: str | None = None
    interface: str | None = None  #: network interface of the workers and scheduler, e.g. 'ib0'

    def __post_init__(self):
        if self.kind not in JOBQUEUE_KINDS:
            raise ConfigError("--cluster", self.kind, "must be one of: " + ", ".join(JOBQUEUE_KINDS))
        if self.cores is not None and self.cores < 1:
            raise ConfigError("--cores", self.cores, "must be >= 1")
        if self.jobs < 1:
            raise ConfigError("--jobs", self.jobs, "must be >= 1")

    def make(self):
        """The dask-jobqueue cluster (nothing submitted yet), or ConfigError."""
        try:
            import dask
            import dask_jobqueue
        except ImportError:
            raise ConfigError("--cluster", self.kind, "needs dask-jobqueue: pip install 'tcpa[cluster]'") from None
        cls_name, submit = JOBQUEUE_KINDS[self.kind]
        if shutil.which(submit) is None:
            raise ConfigError("--cluster", self.kind, f"'{submit}' is not on PATH: run from a {self.kind.upper()} "
                              "login node")
        conf = dask.config.get(f"jobqueue.{self.kind}", default={}) or {}
        given = {k: v for k, v in (("cores", self.cores), ("memory", self.memory), ("walltime", self.walltime),
                                   ("queue", self.queue), ("account", self.account),
                                   ("interface", self.interface)) if v is not None}
        for need in ("cores", "memory"):
            if given.get(need) is None and conf.get(need) is None:
                raise ConfigError(f"--{need}", None, f"--cluster {self.kind} needs the {need} of a job: give "
                                  f"--{need}, or set jobqueue.{self.kind}.{need} in the dask-jobqueue "
                                  "configuration (~/.config/dask/jobqueue.yaml)")
        cores = int(given.get("cores", conf.get("cores")))
        prologue = list(conf.get("job-script-prologue") or []) + [f"export {k}=1" for k in _THREADS_ENV]
        try:
            return getattr(dask_jobqueue, cls_name)(processes=cores, job_script_prologue=prologue, **given)
        except (ValueError, TypeError, KeyError) as exc:
            raise ConfigError("--cluster", self.kind, f"the dask-jobqueue configuration is invalid: "
                              f"{type(exc).__name__}: {exc}") from None


def connect_cluster(n_tasks: int, workers: int | None, scheduler: str | None, wait_s: float = 60.0,
                    jobqueue: JobQueue | None = None):
    """(client, cluster to close or None, threads per worker or 0): the given scheduler's
    (reachable, with workers that run this tcpa version), a batch queue's through dask-jobqueue
    (adapting from one job to jobqueue.jobs; its first worker awaited for wait_s), or a local
    cluster with workers × threads = cores. ConfigError naming the option otherwise."""
    from distributed import Client, LocalCluster

    if scheduler and jobqueue is not None:
        raise ConfigError("--cluster", jobqueue.kind, "not together with --scheduler")
    if jobqueue is not None:
        cluster = jobqueue.make()
        cluster.adapt(minimum_jobs=1, maximum_jobs=jobqueue.jobs)
        client = Client(cluster)
        _await_workers(client, f"--cluster {jobqueue.kind}", wait_s, cluster)
        return client, cluster, 1
    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{wait_s:g}s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError("--scheduler", scheduler, f"cannot be reached ({type(exc).__name__}: {exc})") from None
        _await_workers(client, scheduler, wait_s)
        return client, None, 0
    cores = os.cpu_count() or 1
    w = max(1, min(workers or cores, n_tasks, cores))
    t = max(1, cores // w)
    env = {k: str(t) for k in _THREADS_ENV}
    cluster = LocalCluster(n_workers=w, threads_per_worker=1, processes=True, dashboard_address=None,
                           env=env)
    return Client(cluster), cluster, t


def _await_workers(client, what: str, wait_s: float, cluster=None) -> None:
    """The first worker within wait_s, every worker on this tcpa version; else ConfigError (the
    client and cluster closed)."""
    field, value = ("--scheduler", what) if cluster is None else ("--cluster", what.split()[-1])

    def fail(allowed: str):
        client.close()
        if cluster is not None:
            cluster.close()
        raise ConfigError(field, value, allowed) from None

    try:
        client.wait_for_workers(1, timeout=wait_s)
    except (TimeoutError, OSError):
        fail(f"has no workers after {wait_s:g} s" + (" (jobs still queued? raise --connect-timeout)"
                                                     if cluster is not None else ""))
    versions = client.run(_tcpa_version)
    mine = _tcpa_version()
    other = {w: v for w, v in versions.items() if v != mine}
    if other:
        fail("its workers run another tcpa (" + ", ".join(f"{w}: {v}" for w, v in sorted(other.items()))
             + f"; this is {mine})")


def _tcpa_version() -> str:
    from .. import __version__

    return __version__
