"""tcpa vs CalculiX on the identical exported mesh and increments: wall times, Newton iterations,
their ratio, and the difference in the reference point's displacement and in the stroke.

Both run the same deck content: `mesh.orientation = "element"` (CalculiX holds one frame per
element), `thermal_strain = "secant"` and `thermal_measure = "gradient"` (CalculiX 2.20's
conventions: it subtracts the thermal strain from the displacement gradient; `--thermal-measure
linear` or `stretch` shows how far tcpa's own objective laws are from it).

Each code runs at its default equilibrium tolerances (tcpa: residual 1e-6 of the increment's
first, correction 1e-5 mm; CalculiX: residual 0.5 % of the mean nodal force, *CONTROLS
defaults). With --matched both also run at a second tolerance: CalculiX tightened (residual 1e-6
of the mean force, correction 1e-5, more iterations allowed before a cut-back) and tcpa loosened
(rtol = utol = 1e-4); each run's end displacement is compared with its own code's tightest run,
which shows what a tolerance costs in accuracy, so that the speeds can be compared at equal
accuracy.

    python bench/calculix.py [--turns N] [--per-turn K] [--T-end T] [--T-step dT] [--end guided|paper]
                             [--thermal-measure gradient|linear|stretch] [--matched] [--repeat R]

--repeat R runs each case R times and reports the shortest wall time (this machine is shared and
its timings vary by up to 1.5x from run to run; the answers are the same every time).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from tcpa.config import config_from_dict
from tcpa.export import write_inp
from tcpa.fem.model import build_model
from tcpa.solve.newton import Timings
from tcpa.solve.stepping import StepFailure, run_steps

# CalculiX *CONTROLS: field (R_n, C_n, q0, qu, R_P, eps, C_eps, R_l) and time incrementation
# (I_0, I_R, I_P, I_C, I_L, I_G, I_S, I_A) for the tight run
CCX_TIGHT = ("*CONTROLS, PARAMETERS=FIELD, FIELD=DISPLACEMENT\n1e-6, 1e-5, , , 0.02, 1e-5, 1e-3, 1e-8\n"
             "*CONTROLS, PARAMETERS=TIME INCREMENTATION\n12, 24, 9, 50, 10, 4, , 10\n")


class _EndPoint:
    """Records the reference point's displacement at the end of each step."""

    def __init__(self, ends: dict):
        self.ends = ends

    def on_increment(self, inc) -> None:
        self.ends[inc.step] = inc.state.u_ref.copy()


def run_tcpa(doc: dict):
    """(wall s, {step: u_ref at its end} or None where it failed, Newton iterations, config,
    model)."""
    cfg = config_from_dict(doc)
    t0 = time.perf_counter()
    model = build_model(cfg)
    ends: dict[int, np.ndarray] = {}
    tm = Timings()
    try:
        run_steps(model, [_EndPoint(ends)], timings=tm)
    except StepFailure as exc:
        print(f"tcpa FAILED after {time.perf_counter() - t0:.1f} s: {exc}")
        ends = None
    return time.perf_counter() - t0, ends, tm.iterations, cfg, model


def run_ccx(model, controls: str = ""):
    """(wall s, {time: u_ref}, iterations) or None where CalculiX failed (its output printed)."""
    with tempfile.TemporaryDirectory() as d:
        deck = Path(d) / "model.inp"
        write_inp(model, deck)
        if controls:
            deck.write_text(deck.read_text().replace("*STATIC\n", controls + "*STATIC\n"))
        t0 = time.perf_counter()
        r = subprocess.run([shutil.which("ccx") or "ccx", "-i", "model"], cwd=d, capture_output=True,
                           text=True, env={**os.environ, "OMP_NUM_THREADS": str(os.cpu_count())})
        wall = time.perf_counter() - t0
        if r.returncode != 0 or "Job finished" not in r.stdout:
            print(f"CalculiX FAILED: {r.stdout[-300:]}")
            return None
        text = (Path(d) / "model.dat").read_text()
        sta = (Path(d) / "model.sta").read_text().splitlines()
    vals = {}
    for m in re.finditer(r"displacements \(vx,vy,vz\) for set NREF and time\s+(\S+)\s+\d+\s+(\S+)\s+(\S+)\s+(\S+)", text):
        vals[float(m.group(1))] = np.array([float(m.group(k)) for k in (2, 3, 4)])
    iterations = sum(int(line.split()[3]) for line in sta if re.match(r"\s+\d+\s+\d+\s+\d+\s+\d+\s", line))
    return wall, vals, iterations


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--turns", type=float, default=5.0)
    ap.add_argument("--per-turn", type=int, default=16)
    ap.add_argument("--around", type=int, default=8)
    ap.add_argument("--integration", default="reduced")
    ap.add_argument("--T-end", type=float, default=122.0)
    ap.add_argument("--T-step", type=float, default=5.0)
    ap.add_argument("--end", default="paper", help="'paper' or 'guided' (CalculiX converges badly "
                    "with the paper end's free rotations)")
    ap.add_argument("--thermal-measure", default="gradient", choices=["gradient", "linear", "stretch"])
    ap.add_argument("--matched", action="store_true",
                    help="also run tcpa loosened and CalculiX tightened (see the docstring)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per case; the shortest wall counts")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}")
    doc = {"geometry": {"turns": args.turns},
           "mesh": {"around": args.around, "per_turn": args.per_turn, "orientation": "element",
                    "integration": args.integration},
           "material": {"thermal_strain": "secant", "thermal_measure": args.thermal_measure},
           "loading": {"T_end": args.T_end, "temperature_step": args.T_step, "end": args.end},
           "contact": {"enabled": False}}  # the deck has none
    runs = []  # (label, wall, u_ref after the load step, at the end, iterations)

    def best_tcpa(d):
        out = [run_tcpa(d) for _ in range(args.repeat)]
        return min(out, key=lambda o: o[0])

    def best_ccx(model, controls=""):
        out = [run_ccx(model, controls) for _ in range(args.repeat)]
        out = [o for o in out if o is not None]
        return min(out, key=lambda o: o[0]) if out else None

    wall, ends, its, cfg, model = best_tcpa(doc)
    print(f"mesh: {len(model.mesh.nodes)} nodes, {model.structure.n_dofs} DOF; T {cfg.loading.T0:g} -> "
          f"{args.T_end:g} °C every {args.T_step:g} °C")
    runs.append(("tcpa, default tolerances", wall, ends, its))
    res = best_ccx(model)
    runs.append(("CalculiX, default *CONTROLS", *res) if res else ("CalculiX, default *CONTROLS", None, None, 0))
    if args.matched:
        loose = {**doc, "solver": {"rtol": 1e-4, "utol": 1e-4}}
        wall, ends, its, _, _ = best_tcpa(loose)
        runs.append(("tcpa, rtol = utol = 1e-4", wall, ends, its))
        res = best_ccx(model, CCX_TIGHT)
        runs.append(("CalculiX, tight *CONTROLS", *res) if res else ("CalculiX, tight *CONTROLS", None, None, 0))
    # per run: label, wall, u_ref after the load step, at the end (None where it failed), iterations
    runs = [(lab, w, e[1.0 if lab.startswith("CalculiX") else 1], e[2.0 if lab.startswith("CalculiX") else 2], it)
            if e is not None else (lab, w, None, None, it) for lab, w, e, it in runs]
    done = [r for r in runs if r[3] is not None]
    tight = {}
    for code in ("tcpa", "CalculiX"):  # the tightest finished run of each code
        mine = [r for r in done if r[0].startswith(code)]
        if mine:
            tight[code] = (mine[-1] if code == "CalculiX" else mine[0])[3]
    L0 = cfg.geometry.length

    def stroke(u1, u2):
        return -100 * ((L0 - u2[2]) - (L0 - u1[2])) / (L0 - u1[2])

    print(f"{'run':30s} {'wall s':>7s} {'iters':>6s} {'u_ref,z end (mm)':>17s} {'vs own tightest':>15s} "
          f"{'stroke %':>9s}")
    for label, wall, u1, u2, its in runs:
        if u2 is None:
            print(f"{label:30s} {wall or 0.0:7.1f} {its:6d} {'FAILED':>17s}")
            continue
        own = tight["tcpa" if label.startswith("tcpa") else "CalculiX"]
        dev = np.linalg.norm(u2 - own) / np.linalg.norm(own)
        print(f"{label:30s} {wall:7.1f} {its:6d} {u2[2]:17.7f} {dev * 1e6:12.1f} ppm {stroke(u1, u2):9.4f}")
    if runs[0][3] is None or runs[1][3] is None:
        return
    t_def, c_def = runs[0], runs[1]
    for step, k in ((1, 2), (2, 3)):
        u_t, u_c = t_def[k], c_def[k]
        print(f"end of step {step}: u_ref difference tcpa vs CalculiX (defaults) "
              f"{100 * np.linalg.norm(u_t - u_c) / np.linalg.norm(u_c):.3f} %")
    s_t, s_c = stroke(t_def[2], t_def[3]), stroke(c_def[2], c_def[3])
    print(f"stroke at {args.T_end:g} °C: tcpa {s_t:.4f} %, CalculiX {s_c:.4f} % "
          f"(difference {s_t - s_c:+.4f} points, {100 * (s_t / s_c - 1):+.3f} %)")
    print(f"speed-up, both at default tolerances: {c_def[1] / t_def[1]:.1f}x")
    if len(runs) == 4 and runs[3][3] is not None:
        print(f"speed-up, both tight (tcpa default, CalculiX tight): {runs[3][1] / t_def[1]:.1f}x")
    if len(runs) == 4 and runs[2][3] is not None:
        print(f"speed-up, both loose (tcpa 1e-4, CalculiX default): {c_def[1] / runs[2][1]:.1f}x")


if __name__ == "__main__":
    main()
