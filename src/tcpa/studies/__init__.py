"""Studies: a base case and its variants, each a set of config overrides (docs/studies.md).

A study is a TOML file: `[study]` (name, title, claims = which of the paper's claims the report
checks, x / y = the curve.csv columns to plot), `[base]` (overrides of tcpa's default config, in
the sections of a run config) and one `[[variant]]` per case (name + overrides of the base).
The paper's studies ship in the package (`tcpa study NAME --show` prints one); a user's own file
runs the same way.

Variants run in parallel through Dask (`dask.distributed`): a local cluster sized to the machine
(workers × threads per worker = cores, BLAS / numba threads pinned per worker) or an existing
cluster given by its scheduler address, or a SLURM / PBS queue through dask-jobqueue
(tcpa.studies.clusters). Each variant writes a complete `tcpa run` folder; a
variant whose summary.json is complete for the same resolved config and code version is reused,
one with a checkpoint of the same config resumes, and a failed variant is reported while the
others finish.
"""

from __future__ import annotations

import copy
import math
import re
import shutil
import sys
import time
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from ..config import ConfigError, config_from_dict, resolve
from .clusters import JobQueue, connect_cluster
from .execute import execute_variant, finished, pack, unpack

if TYPE_CHECKING:
    import pandas

__all__ = ["STUDIES", "JobQueue", "Study", "StudyResult", "Variant", "connect_cluster", "load_study",
           "run_studies", "run_study", "run_variant", "study", "study_text"]

STUDIES = ["validation", "chirality", "partitions", "twist", "anisotropy", "cte", "core-shell",
           "load_stroke", "isometric"]
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")


@dataclass(frozen=True)
class Variant:
    name: str
    overrides: dict


@dataclass(frozen=True)
class Study:
    name: str
    title: str
    claims: str  #: which claim checker of tcpa.studies.report applies ('' = none)
    x: str
    y: str
    base: dict
    variants: tuple[Variant, ...]
    text: str  #: the TOML it was read from

    def config_doc(self, variant: Variant, extra: dict | None = None) -> dict:
        """The variant's full config document: base, then the variant, then extra overrides."""
        return _merge(_merge(self.base, variant.overrides), extra or {})


def _merge(a: dict, b: dict) -> dict:
    out = copy.deepcopy(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def study_text(name_or_path: str) -> str:
    """The TOML text of a shipped study (by name) or of a file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ConfigError("study", name_or_path, "no such study file")
        return p.read_text()
    if name_or_path not in STUDIES:
        raise ConfigError("study", name_or_path, "unknown study; allowed: " + ", ".join(STUDIES + ["all"])
                          + ", or a .toml file")
    return resources.files(__package__).joinpath("data", f"{name_or_path}.toml").read_text()


def load_study(name_or_path: str, extra: dict | None = None) -> Study:
    """Read and validate a study; every variant's config is validated here, before anything runs."""
    text = study_text(name_or_path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("study", name_or_path, f"not valid TOML ({exc})") from None
    head = doc.get("study", {})
    for key in doc:
        if key not in ("study", "base", "variant"):
            raise ConfigError(key, doc[key], "unknown table in a study; allowed: [study], [base], [[variant]]")
    name = head.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError("study.name", name, "must be a name of letters, digits, '_', '-' or '.'")
    variants = doc.get("variant", [])
    if not isinstance(variants, list) or not variants:
        raise ConfigError("variant", variants, "a study needs at least one [[variant]]")
    out, seen = [], set()
    for i, v in enumerate(variants):
        v = dict(v)
        vname = v.pop("name", None)
        if not isinstance(vname, str) or not _NAME.match(vname):
            raise ConfigError(f"variant[{i}].name", vname, "must be a name of letters, digits, '_', '-' or '.'")
        if vname in seen:
            raise ConfigError(f"variant[{i}].name", vname, "must be unique in the study")
        seen.add(vname)
        out.append(Variant(vname, v))
    study = Study(name, str(head.get("title", name)), str(head.get("claims", "")),
                  str(head.get("x", "temperature")), str(head.get("y", "stroke_percent")),
                  doc.get("base", {}), tuple(out), text)
    for v in study.variants:
        try:
            config_from_dict(study.config_doc(v, extra))
        except ConfigError as exc:
            raise ConfigError(f"variant {v.name}: {exc.key}", exc.value, exc.allowed) from None
    return study


# ----------------------------------------------------------------------------- one variant
def run_variant(doc: dict, out_dir: str, threads: int = 0, budget_s: float | None = None,
                fields: bool = True) -> dict:
    """Run one variant into out_dir, here: reuse a finished run of the same resolved config and
    code version, resume an interrupted one (tcpa.studies.execute, as a worker would). Never
    raises for a failed run: the result says so."""
    from ..simulation import config_hash

    out = Path(out_dir)
    key = config_hash(resolve(config_from_dict(doc)))
    s = finished(out, key)
    if s is not None:
        return {"status": "reused", "key": key, "wall_s": 0.0, "summary": s}
    prior = pack(out) if (out / "checkpoint.npz").exists() else None
    res = execute_variant(doc, threads, budget_s, prior, fields)
    unpack(res.pop("files"), out, replace=True)
    return res


#: material variants that name the same law as another (docs/model.md, "Material law")
SAME_LAW = {"mat4": "reference"}


def physics_key(cfg) -> str:
    """What a variant computes: its resolved config's (cfg) hash with the material variants that
    name the same law made one (mat4 = reference), so that such variants run once in a study run
    and the others copy their files."""
    import dataclasses

    from ..simulation import config_hash

    if cfg.material.variant in SAME_LAW:
        cfg = dataclasses.replace(cfg, material=dataclasses.replace(cfg.material,
                                                                    variant=SAME_LAW[cfg.material.variant]))
    return config_hash(cfg)


def estimated_cost(cfg) -> float:
    """A variant's relative cost from its resolved config (cfg), to send the dearest first, so
    that a study does not end with one long variant running alone: its cross-section's cells to
    the power 1.5 (a factorisation's work grows faster than the DOF where the section is refined:
    6.7, 31.5 and 116 GFlop for 5, 10 and 20 annuli, 90, 200 and 633 s in `tcpa study all`), times
    its cells along the fiber and its increments."""
    m, ld = cfg.mesh, cfg.loading
    section = m.around * m.per_annulus * cfg.twist.partitions
    heating = abs(ld.T_end - ld.T0) / ld.temperature_step * (2 if ld.cycle else 1)
    return float(section) ** 1.5 * cfg.geometry.turns * m.per_turn * (ld.load_increments + heating)


def copy_variant(primary: dict, src: Path, dst: Path, source_name: str) -> dict:
    """A variant whose resolved config is that of another (already run, `primary` its result):
    its files are copied from src to dst on the client rather than computed again."""
    if primary.get("status") == "failed":  # nothing of an earlier run may stand for it
        if Path(dst).is_dir():
            for f in Path(dst).iterdir():
                if f.is_file():
                    f.unlink()
        return {**primary, "error": f"same config as {source_name}, which failed: {primary.get('error', '')}"}
    Path(dst).mkdir(parents=True, exist_ok=True)
    for f in Path(src).iterdir():
        if f.is_file() and f.name != "checkpoint.npz":
            shutil.copy2(f, Path(dst) / f.name)
    return {"status": "reused", "key": primary.get("key"), "wall_s": 0.0,
            "summary": primary.get("summary"), "from": source_name}


# ----------------------------------------------------------------------------- the study
def run_study(study: Study, out_dir: str | Path, extra: dict | None = None, workers: int | None = None,
              scheduler: str | None = None, log: Callable[[str], None] = print,
              variant_timeout: float | None = None) -> dict:
    """Run every variant (in parallel), then write study.csv, study.png and report.md under
    out_dir/<study name>/. Returns {variant: result}."""
    return run_studies([study], out_dir, extra, workers, scheduler, log, variant_timeout)[study.name]


def run_studies(studies: list[Study], out_dir: str | Path, extra: dict | None = None,
                workers: int | None = None, scheduler: str | None = None,
                log: Callable[[str], None] = print,
                variant_timeout: float | None = None, claims_out: dict | None = None,
                fields: bool = True, retries: int = 2, connect_timeout: float = 30.0,
                jobqueue: JobQueue | None = None) -> dict[str, dict]:
    """Run the variants of several studies on one cluster (all submitted at once, so no worker
    idles while another study's slow variant finishes); each study's study.csv, study.png and
    report.md are written as soon as its last variant is in. variant_timeout: seconds of wall time
    a variant's run may take in this invocation before it stops as failed (its converged
    increments kept; run again, it resumes). claims_out, a dict, receives {study: the claims
    checked} (see tcpa.studies.report.write_outputs). fields: bring the field files back too.
    retries: how often a variant that raised is sent again before it is reported failed (a
    variant whose worker dies is rescheduled by Dask up to its allowed-failures).
    connect_timeout: seconds to wait for the scheduler and its first worker. jobqueue: run on a
    SLURM / PBS queue through dask-jobqueue instead (tcpa.studies.clusters.JobQueue).
    The workers need not share the client's disk: results travel through Dask
    (tcpa.studies.execute). Returns {study: {variant: result}}."""
    from distributed import as_completed

    from ..results import write_atomic
    from ..results.progress import StudyProgress
    from ..simulation import config_hash
    from .report import write_outputs

    t0 = time.perf_counter()
    tasks = [(study, v.name, study.config_doc(v, extra), Path(out_dir) / study.name / v.name)
             for study in studies for v in study.variants]
    client, cluster, threads = connect_cluster(len(tasks), workers, scheduler, connect_timeout,
                                               jobqueue)  # before anything is written
    results: dict[str, dict[str, dict]] = {s.name: {} for s in studies}
    claims: dict[str, list] = {}
    started = {s.name: time.perf_counter() for s in studies}
    done = 0
    # the bar over all variants (when log is a live StudyProgress), else log's plain lines
    bar = log if isinstance(log, StudyProgress) else StudyProgress(live=False, write=log)

    def record(study, name, res, ran=False) -> None:
        nonlocal done
        results[study.name][name] = res
        done += 1
        bar.finished(res["status"], ran)
        msg = res.get("error", "")
        msg = msg or (f"same config as {res['from']}" if res.get("from") else "")
        size = f", {res['bytes'] / 1e6:.2f} MB back" if res.get("bytes") else ""
        bar(f"  {study.name}/{name}: {res['status']}"
            + (f" in {res['wall_s']:.1f} s" if res["status"] != "reused" else "") + size
            + (f" — {msg}" if msg else "") + f"  [{done}/{len(tasks)}, {time.perf_counter() - t0:.0f} s]")
        if len(results[study.name]) == len(study.variants):
            ordered = {v.name: results[study.name][v.name] for v in study.variants}
            results[study.name] = ordered
            root = Path(out_dir) / study.name
            claims[study.name] = write_outputs(study, root, ordered, time.perf_counter() - started[study.name])
            bar(f"tcpa study {study.name}: {root}/study.csv, study.png, report.md")

    try:
        for study in studies:
            root = Path(out_dir) / study.name
            root.mkdir(parents=True, exist_ok=True)
            write_atomic(root / "study.toml", study.text)
        bar(f"tcpa study: {len(tasks)} variants of {len(studies)} studies on "
            f"{len(client.scheduler_info()['workers'])} workers ({threads or '?'} threads each)")
        bar.begin(len(tasks))
        # The client's folders are the cache: finished variants are reused without being sent;
        # variants of the same resolved config (one study's base case is another's variant) run
        # once and the others copy its files; the rest run on the workers, each sent with the
        # files of its interrupted run if there is one.
        futures, first, copies, pending = {}, {}, {}, []
        for study, name, doc, folder in tasks:
            resolved = resolve(config_from_dict(doc))
            key, group = config_hash(resolved), physics_key(resolved)
            if group in first:
                copies.setdefault(group, []).append((study, name, folder))
                continue
            first[group] = (study, name, folder)
            s = finished(folder, key)
            if s is not None:
                record(study, name, {"status": "reused", "key": key, "wall_s": 0.0, "summary": s})
                continue
            prior = pack(folder) if (folder / "checkpoint.npz").exists() else None
            pending.append((-estimated_cost(resolved), len(pending), study, name, doc, folder, key, group, prior))
        for *_, study, name, doc, folder, key, group, prior in sorted(pending, key=lambda p: p[:2]):
            # the dearest first (the scheduler starts them in the order they are sent)
            fut = client.submit(execute_variant, doc, threads, variant_timeout, prior, fields,
                                pure=False, retries=retries, key=f"tcpa-{study.name}-{name}-{time.time_ns()}")
            futures[fut] = (study, name, folder, key, group)
            bar.submitted()
        for group, (study, name, folder) in first.items():  # copies of reused variants
            if name in results[study.name]:
                for s2, n2, f2 in copies.pop(group, []):
                    record(s2, n2, copy_variant(results[study.name][name], folder, f2, f"{study.name}/{name}"))
        for fut in as_completed(futures):
            study, name, folder, key, group = futures[fut]
            try:
                res = fut.result()
                unpack(res.pop("files"), folder, replace=True)
                fut.release()  # its data is on the client now: a worker lost later costs nothing
            except Exception as exc:  # noqa: BLE001 - lost workers past the retries: report, go on
                res = {"status": "failed", "key": key, "error": f"{type(exc).__name__}: {exc}",
                       "wall_s": math.nan}
            record(study, name, res, ran=True)
            for s2, n2, f2 in copies.pop(group, []):
                record(s2, n2, copy_variant(res, folder, f2, f"{study.name}/{name}"))
    finally:
        bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    bar(f"tcpa study: done in {time.perf_counter() - t0:.1f} s")
    if claims_out is not None:
        claims_out.update(claims)
    return results


# ----------------------------------------------------------------------------- library entry
@dataclass(frozen=True)
class StudyResult:
    """What `tcpa.study` returns: the study table (study.csv: temperatures °C, loads N, lengths
    mm, strains, stroke %), the paper's claims it checked, and each variant's status."""

    name: str
    table: "pandas.DataFrame"  #: study.csv: one row per variant and increment
    claims: list[tuple[str, bool | None, str]]  #: (claim, reproduced (None: not checked), numbers)
    variants: dict[str, dict]  #: per variant: status ('done', 'reused', 'resumed', 'failed'), wall_s, ...
    folder: Path  #: where the variants' run folders, study.csv, study.png and report.md are

    @property
    def performance(self) -> "pandas.DataFrame":
        """One row per variant: its summary's performance figures (work and specific work of
        an isotonic test, passive and peak force of an isometric one; docs/model.md, "Load
        modes")."""
        import pandas as pd

        rows = {n: (r.get("summary") or {}).get("performance") or {} for n, r in self.variants.items()}
        return pd.DataFrame.from_dict(rows, orient="index")

    @property
    def failed(self) -> list[str]:
        return [n for n, r in self.variants.items() if r["status"] == "failed"]


def study(name_or_file: str, out_dir: str | Path = "studies", *, overrides: dict | None = None,
          workers: int | None = None, scheduler: str | None = None,
          variant_timeout: float | None = None, progress: bool = False,
          fields: bool = True) -> StudyResult:
    """Run one of the paper's studies (by name) or a study file, its variants in parallel on
    Dask, into out_dir/<study name>/; return its table and claims.

    overrides: config values set in every variant, by section ({"mesh": {"per_turn": 16}}).
    workers: local Dask workers (default one per core); scheduler: an existing cluster's
    address (its workers need not share this disk); fields=False leaves the field files on
    the workers. Finished variants in out_dir are reused, interrupted ones resumed.

    Example:
        >>> res = tcpa.study("chirality", "studies", overrides={"loading": {"T_end": 60.0}})  # doctest: +SKIP
        >>> res.table.groupby("variant")["stroke_percent"].last()  # doctest: +SKIP
        >>> [ok for _, ok, _ in res.claims]  # doctest: +SKIP
    """
    import pandas as pd

    s = load_study(name_or_file, overrides)
    claims: dict[str, list] = {}
    log = (lambda m: print(m, file=sys.stderr, flush=True)) if progress else (lambda m: None)
    variants = run_studies([s], out_dir, overrides, workers, scheduler, log, variant_timeout,
                           claims_out=claims, fields=fields)[s.name]
    root = Path(out_dir) / s.name
    table = pd.read_csv(root / "study.csv")
    return StudyResult(s.name, table, claims.get(s.name, []), variants, root)
