"""Running one variant where its results can travel: on a Dask worker that shares no disk with
the client (docs/studies.md, "Execution").

The worker runs the variant in a scratch folder of its own and returns its result folder's
files as compressed bytes; the client writes them into its own output folder, which is the
cache: a variant finished there for the same resolved config and code version is reused
without being sent; an interrupted one is sent with its files (checkpoint, curve, fields) and
resumes from them on the worker.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
import zlib
from pathlib import Path

from ..config import config_from_dict, resolve
from ..results import write_atomic

__all__ = ["FIELD_FILES", "execute_variant", "finished", "pack", "pin_threads", "unpack"]

FIELD_FILES = ("fields.xdmf", "fields.h5")


def pack(folder: Path, fields: bool = True) -> dict[str, bytes]:
    """The files of a result folder, each zlib-compressed; without fields, the field files are
    left out."""
    folder = Path(folder)
    if not folder.is_dir():
        return {}
    return {f.name: zlib.compress(f.read_bytes(), 1) for f in sorted(folder.iterdir())
            if f.is_file() and not f.name.startswith(".") and (fields or f.name not in FIELD_FILES)}


def unpack(files: dict[str, bytes], folder: Path, replace: bool = False) -> int:
    """Write packed files into folder (each atomically); with replace, the folder's other files
    (an earlier run's fields or pictures) are removed first, so that it holds this result alone.
    Returns the bytes received."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if replace:
        for f in folder.iterdir():
            if f.is_file() and f.name not in files:
                f.unlink()
    for name, blob in files.items():
        write_atomic(folder / Path(name).name, zlib.decompress(blob))
    return sum(len(b) for b in files.values())


def finished(folder: Path, key: str) -> dict | None:
    """The summary of a run finished in folder for the run identity key, or None."""
    path = Path(folder) / "summary.json"
    if not path.exists():
        return None
    try:
        s = json.loads(path.read_text())
    except ValueError:
        return None
    return s if s.get("completed") and s.get("config_hash") == key else None


def pin_threads(threads: int) -> None:
    """On a worker: at most `threads` numba threads (0: leave them as they are)."""
    if threads:
        try:
            import numba

            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        except (ImportError, ValueError):
            pass


def execute_variant(doc: dict, threads: int = 0, budget_s: float | None = None,
                    prior: dict[str, bytes] | None = None, fields: bool = True) -> dict:
    """Run one variant's config document in a scratch folder (on a Dask worker, or here),
    starting from the packed files of an interrupted run (prior) if given, and return
    {status: 'done' | 'resumed' | 'failed', key, wall_s, summary, error?, files (packed), bytes}.
    Never raises for a failed run: the result says so, and its files (the converged increments
    and the checkpoint) come back too."""
    pin_threads(threads)
    from ..results import ResumeError
    from ..simulation import config_hash, run
    from ..solve.stepping import StepFailure

    t0 = time.perf_counter()
    cfg = config_from_dict(doc)
    key = config_hash(resolve(cfg))
    scratch = Path(tempfile.mkdtemp(prefix="tcpa-variant-"))
    try:
        if prior:
            unpack(prior, scratch)
        resume = (scratch / "checkpoint.npz").exists()
        out: dict = {"key": key}
        try:
            try:
                result = run(cfg, scratch, progress=False, resume=resume, budget_s=budget_s)
            except ResumeError:  # a checkpoint of another config: start afresh
                for f in scratch.iterdir():
                    f.unlink()
                resume = False
                result = run(cfg, scratch, progress=False, resume=False, budget_s=budget_s)
            out.update(status=("resumed" if resume else "done") if result.completed else "failed",
                       summary=result.summary)
        except StepFailure as exc:
            out.update(status="failed", error=str(exc))
        except Exception as exc:  # noqa: BLE001 - one variant's crash must not stop the study
            out.update(status="failed", error=f"{type(exc).__name__}: {exc}")
        out["wall_s"] = time.perf_counter() - t0
        out["files"] = pack(scratch, fields)
        out["bytes"] = sum(len(b) for b in out["files"].values())
        return out
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
