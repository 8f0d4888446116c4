"""The element kernel's speed: elements per second of residual + consistent tangent and of the
residual alone, at each numba thread count up to the cores, for the default validation coil at a
heated state (80 °C, the state after one Newton correction from zero), with the contact term and
without it; beside it, one PARDISO re-factorisation of the same tangent, so the two costs a
Newton iteration pays can be compared.

    python bench/assembly.py [--repeat 10] [--per-turn K] [--around A]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numba
import numpy as np

from tcpa.config import Contact, Mesh, default_config
from tcpa.fem.assembly import State
from tcpa.fem.model import build_model
from tcpa.solve.linear import LinearSolver


def best_of(repeat: int, f) -> float:
    """Smallest wall time of `repeat` calls of f(), s."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--per-turn", type=int, default=8)
    ap.add_argument("--around", type=int, default=8)
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    print(f"cores: {cores}")
    for contact in (False, True):
        cfg = default_config()
        cfg = cfg.replace(mesh=Mesh(around=args.around, per_turn=args.per_turn),
                          contact=dataclasses.replace(cfg.contact, enabled=contact))
        model = build_model(cfg)
        st = model.structure
        n_el = sum(len(b.connectivity) for b in model.mesh.blocks)
        C, E = model.material_arrays(80.0)
        P = model.load_vector(cfg.loading.load)
        state = State(np.zeros_like(model.mesh.nodes))
        a = st.assemble(state, C, E, P, True)  # compiles the kernels
        r, data = a.residual, a.tangent
        ls = LinearSolver("pardiso")
        ls.factorize(st.upper_matrix(data), st.matrix(data))
        state = st.update(state, ls.solve(-r), 1.0)
        print(f"contact {'on' if contact else 'off'}: {n_el} elements, {st.n_dofs} DOF")
        for threads in range(1, cores + 1):
            numba.set_num_threads(threads)
            tk = best_of(args.repeat, lambda: st.assemble(state, C, E, P, True))
            tr = best_of(args.repeat, lambda: st.assemble(state, C, E, P, False))
            print(f"  {threads} thread(s): residual + tangent {tk * 1e3:7.1f} ms ({n_el / tk:8.0f} "
                  f"elements/s), residual only {tr * 1e3:7.1f} ms ({n_el / tr:8.0f} elements/s)")
        data = st.assemble(state, C, E, P, True).tangent
        tf = best_of(3, lambda: ls.factorize(st.upper_matrix(data), st.matrix(data)))
        ts = best_of(3, lambda: ls.solve(-r))
        print(f"  PARDISO re-factorisation {tf * 1e3:.1f} ms, solve {ts * 1e3:.1f} ms "
              f"(all threads): assembly of the tangent is {tk / (tk + tf):.0%} of assembly + factorisation")


if __name__ == "__main__":
    main()
