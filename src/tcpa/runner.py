"""One simulation from a Config to its result files: build the model, run the load and heating
steps, and write curve.csv (every converged increment, as it converges), fields.xdmf, stroke.png,
summary.json and config.resolved.toml into the output folder."""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import io
import math
import platform
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .config import Config, to_dict, to_toml
from .fem.model import build_model
from .materials import resolved_config
from .results import CurveRow, FieldWriter, coil_lengths, plot_stroke, write_atomic, write_curve, write_json
from .solve.linear import LinearSolver
from .solve.newton import Timings
from .fem.assembly import State
from .solve.stepping import Increment, StepFailure, run_steps

__all__ = ["RunResult", "ResumeError", "run", "versions", "config_hash"]


class ResumeError(RuntimeError):
    pass


def versions() -> dict[str, str]:
    out = {"tcpa": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "numba", "pypardiso", "mkl", "meshio", "h5py"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


@dataclass
class RunResult:
    table: list[dict]
    summary: dict
    completed: bool


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def config_hash(resolved: Config) -> str:
    """Identity of a run: the resolved config and the code version."""
    return hashlib.sha256((to_toml(resolved, comments=False) + __version__).encode()).hexdigest()[:16]


def _save_checkpoint(path: Path, key: str, rows: list[CurveRow], L_loaded: list[float], inc: Increment,
                     state: State, previous, n_fields: int) -> None:
    arrays = dict(key=np.array(key), rows=np.array([dataclasses.astuple(r) for r in rows], dtype=float),
                  L_loaded=np.array(L_loaded, dtype=float), step=np.array(inc.step),
                  value=np.array(inc.value), u=state.u, u_ref=state.u_ref, psi=state.psi,
                  n_fields=np.array(n_fields))
    if previous is not None:
        arrays.update(prev_value=np.array(previous[0]), prev_u=previous[1].u,
                      prev_u_ref=previous[1].u_ref, prev_psi=previous[1].psi)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(path, buf.getvalue())


def run(cfg: Config, out_dir: str | Path, progress: bool = True, resume: bool = False,
        budget_s: float | None = None) -> RunResult:
    """Run cfg, writing its results into out_dir. Raises StepFailure (after writing every converged
    increment) when an increment cannot converge even after the cut-backs.

    After every converged increment the state is checkpointed (checkpoint.npz, atomically); with
    resume=True a run of the same resolved config continues from its last checkpoint. budget_s:
    wall-clock seconds after which the run stops as failed (StepFailure) at its next increment
    attempt, keeping what converged (a study's `--variant-timeout`; not part of the config)."""
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    resolved = resolved_config(cfg)
    key = config_hash(resolved)
    ckpt_path = out / "checkpoint.npz"
    ckpt = None
    if resume and ckpt_path.exists():
        ckpt = dict(np.load(ckpt_path))
        if str(ckpt["key"]) != key:
            raise ResumeError(f"{ckpt_path} belongs to another configuration or code version; "
                              "run without --resume (or into another folder)")
    write_atomic(out / "config.resolved.toml",
                 "# the fully resolved configuration of this run\n" + to_toml(resolved, comments=False))
    log = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda msg: None)
    t0 = time.perf_counter()
    model = build_model(cfg)
    t_setup = time.perf_counter() - t0
    st = model.structure
    log(f"tcpa: {len(model.mesh.nodes)} nodes, {model.mesh.n_elements} elements, {st.n_dofs} DOF "
        f"(mesh {model.mesh_seconds:.1f} s, setup {t_setup:.1f} s)")
    L0 = model.length
    if ckpt is None:
        write_curve(out / "curve.csv", [])  # the header, so that even a first-increment failure leaves a curve
    rows: list[CurveRow] = []
    L_loaded: list[float] = []
    start = state0 = previous0 = None
    if ckpt is not None:
        rows = [CurveRow(int(r[0]), *map(float, r[1:5]), int(r[5]), *map(float, r[6:]))
                for r in ckpt["rows"]]
        L_loaded = [float(x) for x in ckpt["L_loaded"]]
        start = (int(ckpt["step"]), float(ckpt["value"]))
        state0 = State(ckpt["u"], ckpt["u_ref"], ckpt["psi"])
        if "prev_u" in ckpt:
            previous0 = (float(ckpt["prev_value"]), State(ckpt["prev_u"], ckpt["prev_u_ref"], ckpt["prev_psi"]))
        log(f"tcpa: resuming after increment {len(rows)} (step {start[0]}, "
            f"{'load factor' if start[0] == 1 else 'T'} = {start[1]:g})")
    cells = [(eb.kind, eb.connectivity) for eb in model.mesh.blocks]
    fields = (FieldWriter(out / "fields.xdmf", model.mesh.nodes, cells,
                          {"annulus": [eb.annulus.astype(np.int64) for eb in model.mesh.blocks],
                           "core": [eb.core.astype(np.int64) for eb in model.mesh.blocks],
                           "a1": model.element_axis()},
                          keep=int(ckpt["n_fields"]) if ckpt is not None else 0,
                          point_fields=("contact_gap", "contact_pressure") if st.contact else ())
              if cfg.output.xdmf else None)
    ld = cfg.loading

    def on_increment(inc: Increment, state, previous) -> None:
        length = model.length_of(state)
        extra = {}
        if model.kind == "fiber":
            eps, kappa = model.fiber_measures(state)
            extra = dict(twist_rate=kappa, axial_strain=eps, torque=float(st.reaction[5]))
        point_data = None
        if st.contact is not None:
            cs = st.contact_state(state)
            near = cs.gap[np.isfinite(cs.gap)]
            extra = dict(contact_force=st.contact.total_force(cs),
                         contact_points=float((cs.gap < 0).sum()),
                         min_gap=float(near.min()) if len(near) else math.nan)
            gap_n, p_n = st.contact.nodal_fields(cs, len(model.mesh.nodes))
            point_data = {"contact_gap": gap_n, "contact_pressure": p_n}
        rows.append(CurveRow(inc.step, inc.temperature, inc.load, length,
                             float(np.degrees(state.psi[2])), inc.status.iterations, **extra))
        if inc.step == 1 and abs(inc.load - ld.load) <= 1e-12 * max(ld.load, 1.0) and not L_loaded:
            L_loaded.append(length)
        table = coil_lengths(rows, L0, L_loaded[0] if L_loaded else None)
        write_curve(out / "curve.csv", table)
        if fields is not None:
            fields.add(float(len(rows)), state.u, inc.temperature, point_data)
        _save_checkpoint(ckpt_path, key, rows, L_loaded, inc, state, previous,
                         len(fields.times) if fields is not None else 0)
        d = table[-1]
        stroke = f"{d['stroke_percent']:7.3f} %" if d["stroke_percent"] != "" else "    –    "
        log(f"  step {inc.step}  T = {inc.temperature:7.2f} °C  P = {inc.load:.4g} N  "
            f"L = {length:.5f} mm  stroke {stroke}  Newton {inc.status.iterations:2d}  "
            f"[{time.perf_counter() - t_start:6.1f} s]")

    solver = LinearSolver(cfg.solver.linear_solver)
    timings = Timings()
    completed, failure, error = False, None, None
    try:
        if ckpt is not None and rows:
            write_curve(out / "curve.csv", coil_lengths(rows, L0, L_loaded[0] if L_loaded else None))
        run_steps(model, on_increment, state=state0, start=start, previous=previous0,
                  solver=solver, timings=timings,
                  deadline=None if budget_s is None else time.monotonic() + budget_s)
        completed = True
    except StepFailure as exc:
        failure, error = str(exc), exc
    finally:
        solver.release()  # the factors live in the solver library's memory, not Python's
        table = coil_lengths(rows, L0, L_loaded[0] if L_loaded else None)
        heat = [d for d in table if d["step"] == 2 and d["stroke_percent"] != ""]
        wall = time.perf_counter() - t_start
        summary = {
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
                          "newton_iterations": timings.iterations,
                          "factorizations": timings.factorizations},
            "linear_solver": solver.kind,
            "peak_rss_mb": _peak_rss_mb(),
            "length_initial_mm": L0,
            "length_loaded_mm": L_loaded[0] if L_loaded else None,
            "peak_stroke_percent": max((d["stroke_percent"] for d in heat), default=None),
            "final": table[-1] if table else None,
            "increments": len(table),
            "versions": versions(),
        }
        write_json(out / "summary.json", summary)
        if cfg.output.plot and heat:
            g = cfg.geometry
            plot_stroke(out / "stroke.png", table,
                        f"D {g.coil_diameter:g}, d {g.fiber_diameter:g}, p {g.pitch:g} mm, "
                        f"α_f {cfg.twist.surface_angle:g}°, {cfg.twist.chirality}, P {ld.load:g} N")
    if error is not None:
        raise error
    return RunResult(table, summary, completed)
