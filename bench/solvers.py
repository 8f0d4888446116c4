"""Sparse direct solvers on tcpa's own tangent (the default validation coil, heated state):
factorisation and solve time, peak memory of each, for the solvers installed here.

    python bench/solvers.py [--per-turn K] [--around A]
    python bench/solvers.py --parametric [--partitions N]

PARDISO (pypardiso, MKL) symmetric indefinite, first factorisation (analysis + numeric) and a
re-factorisation reusing the analysis, in double and in single precision
(`solver.factor_precision`), with the GMRES iterations that single factors need to reach 1e-3
and 1e-6 (what a Newton step asks of them); SciPy SuperLU (COLAMD / MMD orderings). CHOLMOD
(scikit-sparse) and MUMPS (python-mumps) are measured when importable. --parametric: the
studies' parametric coil (D = 3.36 mm, d = 1 mm, p = 2 mm, α_f = 42°, unloaded) instead of the
default coil, with `twist.partitions` annuli.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np
import scipy.sparse.linalg as spla

from tcpa.config import Mesh, config_from_dict, default_config
from tcpa.fem.assembly import State
from tcpa.fem.model import build_model
from tcpa.solve.linear import LinearSolver
from tcpa.solve.newton import _gmres


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--per-turn", type=int, default=16)
    ap.add_argument("--around", type=int, default=8)
    ap.add_argument("--parametric", action="store_true")
    ap.add_argument("--partitions", type=int, default=5)
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}")
    cfg = default_config()
    if args.parametric:
        cfg = config_from_dict({"geometry": {"coil_diameter": 3.36, "fiber_diameter": 1.0, "pitch": 2.0},
                                "twist": {"surface_angle": 42.0, "partitions": args.partitions},
                                "loading": {"load": 0.0}})
    else:
        cfg = cfg.replace(mesh=Mesh(around=args.around, per_turn=args.per_turn))
    model = build_model(cfg)
    st = model.structure
    C, E = model.material_arrays(80.0)
    a = st.assemble(State(np.zeros_like(model.mesh.nodes)), C, E,
                    model.load_vector(0.0 if args.parametric else 0.1))
    r, data = a.residual, a.tangent
    full, upper = st.matrix(data), st.upper_matrix(data)
    b = -r
    print(f"matrix: {st.n_dofs} DOF, {full.nnz} nonzeros (upper {upper.nnz})")
    rows = []
    for precision in ("double", "single"):
        ls = LinearSolver("pardiso", precision)
        for label in ("first (analysis + factor)", "re-factor (analysis reused)"):
            t0 = time.perf_counter()
            ls.factorize(upper, full)
            t1 = time.perf_counter()
            x = ls.solve(b, refine=0)
            t2 = time.perf_counter()
            rows.append((f"PARDISO {precision} {label}", t1 - t0, t2 - t1,
                         np.linalg.norm(full @ x - b) / np.linalg.norm(b)))
        if precision == "single":
            its = [_gmres(full, b, ls.precondition, tol, 100)[1] for tol in (1e-3, 1e-6)]
            print(f"GMRES on single factors: {its[0]} iterations to 1e-3, {its[1]} to 1e-6")
        ls.release()
    for order in ("COLAMD", "MMD_AT_PLUS_A"):
        t0 = time.perf_counter()
        try:
            lu = spla.splu(full.tocsc(), permc_spec=order)
        except MemoryError:
            rows.append((f"SuperLU {order}", float("nan"), float("nan"), float("nan")))
            continue
        t1 = time.perf_counter()
        x = lu.solve(b)
        t2 = time.perf_counter()
        rows.append((f"SuperLU {order} (fill {lu.L.nnz + lu.U.nnz})", t1 - t0, t2 - t1,
                     np.linalg.norm(full @ x - b) / np.linalg.norm(b)))
    rows += _cholmod(full, b) + _mumps(full, upper, b)
    for label, tf, ts, res in rows:
        print(f"{label:45s} factor {tf:8.2f} s  solve {ts:6.3f} s  rel. residual {res:.1e}")
    print(f"peak RSS of the process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


def _cholmod(full, b) -> list[tuple]:
    """CHOLMOD (scikit-sparse): supernodal LLᵀ, analysis once, then numeric re-factorisations.
    The tangent of a stable equilibrium is positive definite; CHOLMOD refuses it otherwise."""
    try:
        from sksparse.cholmod import CholmodError, analyze
    except ImportError:
        return [("CHOLMOD (scikit-sparse not installed)", float("nan"), float("nan"), float("nan"))]
    A = full.tocsc()
    out = []
    try:
        t0 = time.perf_counter()
        f = analyze(A)
        f.cholesky_inplace(A)
        t1 = time.perf_counter()
        x = f(b)
        t2 = time.perf_counter()
        fill = f.L().nnz
        out.append((f"CHOLMOD first (analysis + factor, fill {fill})", t1 - t0, t2 - t1,
                    np.linalg.norm(full @ x - b) / np.linalg.norm(b)))
        t0 = time.perf_counter()
        f.cholesky_inplace(A)
        t1 = time.perf_counter()
        x = f(b)
        t2 = time.perf_counter()
        out.append(("CHOLMOD re-factor (analysis reused)", t1 - t0, t2 - t1,
                    np.linalg.norm(full @ x - b) / np.linalg.norm(b)))
    except CholmodError as exc:
        out.append((f"CHOLMOD failed: {exc}", float("nan"), float("nan"), float("nan")))
    return out


def _mumps(full, upper, b) -> list[tuple]:
    """MUMPS (python-mumps, sequential), symmetric (LDLᵀ with pivoting), analysis reused."""
    try:
        import mumps
    except ImportError:
        return [("MUMPS (python-mumps not installed)", float("nan"), float("nan"), float("nan"))]
    out = []
    ctx = mumps.Context()
    t0 = time.perf_counter()
    ctx.set_matrix(upper.tocoo(), symmetric=True)
    ctx.factor()
    t1 = time.perf_counter()
    x = ctx.solve(b)
    t2 = time.perf_counter()
    out.append(("MUMPS first (analysis + factor)", t1 - t0, t2 - t1,
                np.linalg.norm(full @ x - b) / np.linalg.norm(b)))
    t0 = time.perf_counter()
    ctx.factor(reuse_analysis=True)
    t1 = time.perf_counter()
    x = ctx.solve(b)
    t2 = time.perf_counter()
    out.append(("MUMPS re-factor (analysis reused)", t1 - t0, t2 - t1,
                np.linalg.norm(full @ x - b) / np.linalg.norm(b)))
    return out


if __name__ == "__main__":
    main()
