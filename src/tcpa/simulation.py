"""One simulation in memory: `simulate(cfg)` builds the model, runs the load and heating steps
and returns a `Result`; nothing is written unless an observer writes it (`tcpa run` passes the
result folder's writer, checkpointer and progress printer)."""

from __future__ import annotations

import hashlib
import importlib.metadata
import math
import platform
import resource
import time
from pathlib import Path
from typing import Sequence

from . import __version__
from .config import Config, resolve, to_dict, to_toml
from .fem.model import build_model
from .results import Checkpoint, Checkpointer, CurveRecorder, Result, ResultWriter, RunContext
from .results.progress import RunProgress
from .results.performance import performance
from .solve.linear import LinearSolver
from .solve.newton import Timings
from .solve.stepping import StepFailure, run_steps

__all__ = ["config_hash", "run", "simulate", "versions"]


def versions() -> dict[str, str]:
    """The versions of tcpa, Python and the numerical packages, as summary.json records them."""
    out = {"tcpa": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "numba", "pypardiso", "mkl", "meshio", "h5py"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


def config_hash(resolved: Config) -> str:
    """Identity of a run: the resolved config and the code version ([drive] left out: a run does
    not use it)."""
    return hashlib.sha256((to_toml(resolved, comments=False, exclude=("drive",)) + __version__).encode()).hexdigest()[:16]


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def simulate(cfg: Config, *, progress: bool = False, observers: Sequence = (),
             resume: Checkpoint | None = None, budget_s: float | None = None,
             keep_fields: bool = True) -> Result:
    """Run one case in memory and return its Result (curve, summary, resolved config, model,
    final state).

    progress: show the progress on stderr (a live line on a terminal, else a line per converged
    increment). observers: objects with `on_increment(increment)` (and optionally
    `start(run_context)` and `finish(result)`), called in order after the built-in curve recorder. resume: a `tcpa.results.Checkpoint` to continue
    from. budget_s: wall-clock seconds after which the run stops as failed at its next increment.
    keep_fields: keep every increment's displacement in memory (for `Result.fields()` and
    `Result.save`).

    When an increment cannot converge even after the cut-backs, StepFailure is raised after the
    observers have finished; its `result` attribute holds the converged increments.

    Example:
        >>> import tcpa
        >>> res = tcpa.simulate(tcpa.Config.default().replace(**{"loading.T_end": 60.0}))  # doctest: +SKIP
        >>> res.final("stroke_percent")  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    resolved = resolve(cfg)
    key = config_hash(resolved)
    log = RunProgress() if progress else None
    t0 = time.perf_counter()
    model = build_model(cfg)
    t_setup = time.perf_counter() - t0
    st = model.structure
    if log is not None:
        log.write(f"tcpa: {len(model.mesh.nodes)} nodes, {model.mesh.n_elements} elements, "
                  f"{st.n_dofs} DOF (mesh {model.mesh_seconds:.1f} s, setup {t_setup:.1f} s)")
    recorder = CurveRecorder(model, keep_fields)
    start = state0 = previous0 = earlier0 = None
    context = RunContext(model, resolved, key, recorder, t_start)
    if resume is not None:
        recorder.restore(resume.records, resume.L_loaded)
        start, state0, previous0, earlier0 = resume.start, resume.state, resume.previous, resume.earlier
        if resume.pattern is not None:
            model.restore_pattern(resume.pattern)
        context.resumed_fields = resume.n_fields
        if log is not None:
            log.write(f"tcpa: resuming after increment {len(resume.records)} (step {start[0]}, "
                      f"{'load factor' if start[0] == 1 else 'T'} = {start[1]:g})")
    chain = [recorder, *observers] + ([log] if log is not None else [])
    for obs in chain:
        if hasattr(obs, "start"):
            obs.start(context)
    solver = LinearSolver(cfg.solver.linear_solver, cfg.solver.factor_precision)
    timings = Timings()
    completed, failure, error, state = False, None, None, state0
    try:
        state = run_steps(model, chain, state=state0, start=start, previous=previous0, solver=solver,
                          timings=timings, earlier=earlier0,
                          deadline=None if budget_s is None else time.monotonic() + budget_s)
        completed = True
    except StepFailure as exc:
        failure, error = str(exc), exc
    finally:
        solver.release()  # the factors live in the solver library's memory, not Python's
        if recorder.last is not None:
            state = recorder.last.state
        curve = recorder.curve()
        summary = _summary(cfg, resolved, key, model, curve, recorder, completed, failure, timings,
                           solver, t_setup, time.perf_counter() - t_start)
        result = Result(curve, summary, resolved, model, state,
                        recorder.fields if keep_fields else None, recorder.last, key)
        for obs in chain:
            if hasattr(obs, "finish"):
                obs.finish(result)
    if error is not None:
        error.result = result
        raise error
    return result


def _summary(cfg, resolved, key, model, curve, recorder, completed, failure, timings, solver,
             t_setup, wall) -> dict:
    st = model.structure
    heat = curve[(curve["step"] == 2) & curve["stroke_percent"].notna()]
    return {
        "completed": completed,
        "failure": failure,
        "config_hash": key,
        "inputs": to_dict(resolved),
        "mesh": {"kind": cfg.mesh.kind, "nodes": len(model.mesh.nodes),
                 "elements": model.mesh.n_elements,
                 "elements_by_type": {eb.kind: len(eb.connectivity) for eb in model.mesh.blocks},
                 "layers": model.mesh.layers, "dof": st.n_dofs, "matrix_nnz": st.nnz},
        "timings_s": {"total": wall, "meshing": model.mesh_seconds,
                      "setup": t_setup - model.mesh_seconds, "assembly": timings.assembly,
                      "factorization": timings.factorize, "linear_solve": timings.solve,
                      "contact": st.contact_seconds,
                      "newton_iterations": timings.iterations,
                      "factorizations": timings.factorizations,
                      "gmres_iterations": timings.krylov_iterations,
                      "shifted_factorizations": timings.shifts,
                      "single_factorizations": solver.single_factorizations},
        "linear_solver": solver.kind,
        "factor_precision": solver.precision if solver.kind == "pardiso" else "double",
        "peak_rss_mb": _peak_rss_mb(),
        "length_initial_mm": recorder.L0,
        "length_loaded_mm": recorder.L_loaded,
        "peak_stroke_percent": float(heat["stroke_percent"].max()) if len(heat) else None,
        "performance": performance(curve, cfg.loading.mode, cfg.loading.load, cfg.loading.T_end,
                                   model.cross_section,
                                   resolved.material.density * 1e-9 * model.cross_section * model.fiber_length),
        "final": _row(curve.iloc[-1]) if len(curve) else None,
        "increments": len(curve),
        "stagnated_increments": recorder.stagnated,
        "versions": versions(),
    }


def _row(row) -> dict:
    """A curve row as summary.json records it: integers as integers, '' where a value does not
    apply."""
    from .results import INTEGER_COLUMNS

    out = {}
    for c, v in row.items():
        if isinstance(v, float) and math.isnan(v):
            out[c] = ""
        else:
            out[c] = int(v) if c in INTEGER_COLUMNS else float(v)
    return out


def run(cfg: Config, out_dir: str | Path, progress: bool = True, resume: bool = False,
        budget_s: float | None = None) -> Result:
    """`tcpa run`: simulate cfg, writing its result folder into out_dir as it goes (curve.csv
    after every increment, a checkpoint per increment, the fields, then summary.json and
    stroke.png). With resume=True a run of the same resolved config continues from its last
    checkpoint (ResumeError if the checkpoint is another config's). Raises StepFailure (after
    writing every converged increment) when an increment cannot converge."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / "checkpoint.npz"
    checkpoint = None
    if resume and ckpt_path.exists():
        checkpoint = Checkpoint.load(ckpt_path, config_hash(resolve(cfg)))
    writer = ResultWriter(out, cfg.output.xdmf, cfg.output.plot)
    observers = [writer, Checkpointer(ckpt_path, writer)]
    return simulate(cfg, progress=progress, observers=observers, resume=checkpoint, budget_s=budget_s,
                    keep_fields=False)
