"""Contact: Hertz line contact of two parallel fibers, the cost of contact, and whether the
paper's parametric coil closes by 140 °C under each thermal-strain convention.

    python bench/contact.py hertz [--around 128 --rings 16 --grading 0.9 --loads 0.25,0.5,1,2]
    python bench/contact.py cost [--case validation|parametric] [--per-turn 16] [--friction 0]
                                 [--rounds 1] [--one-after-the-other]
    python bench/contact.py closing [--convention integral|secant] [--pitch 2.0]
    python bench/contact.py compression [--pitch 1.3 --turns 2.25]
    python bench/contact.py solid [--pitch 1.3 --turns 3 --end paper --friction 0]
    python bench/contact.py cycle [--friction 0.3 --per-turn 8]
    python bench/contact.py tangent [--around 64 --friction 0] [--repeat 20]

Prints its figures and the machine's core count.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from tcpa.config import config_from_dict
from tcpa.fem.model import build_contact, build_model
from tcpa.solve.newton import Timings
from tcpa.solve.stepping import run_steps
from tcpa.verification import coil_compression, hertz_parallel_fibers

PARAMETRIC = {"geometry": {"coil_diameter": 3.36, "fiber_diameter": 1.0, "pitch": 2.0},
              "twist": {"surface_angle": 42.0, "partitions": 5},
              "loading": {"load": 0.0, "T_end": 140.0}}


def hertz(args) -> None:
    rows = hertz_parallel_fibers(line_loads=tuple(float(v) for v in args.loads.split(",")),
                                 around=args.around, rings=args.rings, grading=args.grading)
    E_star = 1000.0 / (2 * (1 - 0.3**2))
    print("P (N/mm) | b FE (mm) | b Hertz | diff | p0 FE (MPa) | p0 Hertz | diff | approach (mm)")
    for r in rows:
        print(f"{r.line_load:6.1f} | {r.half_width:.4f} | {r.half_width_hertz:.4f} | "
              f"{100 * (r.half_width / r.half_width_hertz - 1):+.1f} % | {r.peak_pressure:.1f} | "
              f"{r.peak_pressure_hertz:.1f} | {100 * (r.peak_pressure / r.peak_pressure_hertz - 1):+.1f} % | "
              f"{r.approach:.6f}")
    theory = -1.0 / (math.pi * E_star)
    for a, b in zip(rows, rows[1:]):
        slope = (b.approach / b.line_load - a.approach / a.line_load) / math.log(b.line_load / a.line_load)
        print(f"d(δ/P)/d ln P between {a.line_load:g} and {b.line_load:g} N/mm: {slope:.4e} mm²/N "
              f"(Hertz -1/(π E*) = {theory:.4e}, {100 * (slope / theory - 1):+.1f} %)")


def _run(doc: dict, echo: bool = False):
    cfg = config_from_dict(doc)
    t0 = time.perf_counter()
    model = build_model(cfg)
    st = model.structure
    tb = time.perf_counter()
    probe = st.contact or build_contact(cfg, model.mesh, model.centerline)
    built = time.perf_counter() - tb  # the contact surface's build (inside build_model with contact)
    out, steps = [], []
    timings = Timings()
    probing = [0.0]  # s, this script's own contact evaluations (not the run's)

    class Probe:
        def on_increment(self, inc):
            _record(inc)

    def _record(inc):
        s = inc.state
        before = probe.seconds
        cr = probe.evaluate(st.nodes + s.u, False, s.history)
        probing[0] += probe.seconds - before
        g = cr.gap[np.isfinite(cr.gap)]
        out.append((inc.step, inc.temperature, model.length_of(s), g.min() if len(g) else math.nan,
                    probe.total_force(cr) if st.contact else 0.0))
        steps.append((inc.temperature, inc.status.iterations, inc.status.factorizations))
        if echo and inc.step == 2:  # as it goes: a long closing run can be stopped at any time
            step, T, L, gmin, F = out[-1]
            print(f"  T {T:7.2f} °C  L {L:.4f} mm  min gap {gmin:+.5f} mm  contact force {F:.4f} N  "
                  f"[{time.perf_counter() - t0:.0f} s]", flush=True)

    try:
        run_steps(model, [Probe()], timings=timings)
        ok = True
    except Exception as exc:  # noqa: BLE001 - report how far it got
        print(f"  stopped: {exc}")
        ok = False
    # the contact run's time in contact code (the probe's evaluations taken out), or the run
    # without contact's time to build its probe's surface (the same one the contact run builds)
    contact = (st.contact_seconds - probing[0], None) if st.contact is not None else (None, built)
    return time.perf_counter() - t0, out, st.n_dofs, ok, timings, steps, contact


def _run_all(docs: list[dict]) -> list:
    """_run of each config in turn (one process's share of the side-by-side cost runs)."""
    return [_run(d) for d in docs]


def cost(args) -> None:
    """Wall time, Newton iterations and factorisations of one coil with and without contact;
    then, for the increments whose end state carries contact force, the iterations of the Newton
    attempt that converged it against those of the run without contact at the same temperature
    (the totals count every attempt, failed ones before a cut-back included)."""
    base = {} if args.case == "validation" else PARAMETRIC
    doc = {**base, "mesh": {"per_turn": args.per_turn}}
    docs = {enabled: {**doc, "contact": {"enabled": enabled,
                                          "friction": args.friction if enabled else 0.0}}
            for enabled in (False, True)}
    walls = {False: [], True: []}
    if args.one_after_the_other:
        runs = {enabled: _run(d) for enabled, d in docs.items()}
        print("runs one after the other")
    else:
        # side by side, one thread each (as a study's two workers run), crossed: one process runs
        # the case without contact and then the one with it, the other process the reverse, so
        # that each case runs twice, each time beside a run of the other process, and neither
        # has the machine to itself at the end (the shorter run finishing first)
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
            os.environ[var] = "1"  # read by the workers' libraries as they load
        runs, ratios = {}, []
        for _ in range(args.rounds):  # this machine's speed drifts: each round its own ratio
            with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
                orders = ((False, True), (True, False))
                futures = [pool.submit(_run_all, [docs[e] for e in order]) for order in orders]
                results = [f.result() for f in futures]
            for order, res in zip(orders, results):
                for enabled, r in zip(order, res):
                    walls[enabled].append(r[0])
                    runs.setdefault(enabled, r)
            ratios.append(sum(walls[True][-2:]) / sum(walls[False][-2:]) - 1)
        for enabled in walls:  # the mean of its runs
            runs[enabled] = (sum(walls[enabled]) / len(walls[enabled]),) + runs[enabled][1:]
        print("runs side by side, one thread each, crossed (each case twice a round: its walls, "
              "and their mean)")
    for enabled in (False, True):
        wall, rows, dof, ok, tm, steps, _ = runs[enabled]
        if walls[enabled]:
            print(f"  contact {'on' if enabled else 'off'}: "
                  f"{', '.join(f'{w:.1f}' for w in walls[enabled])} s")
        first = next((T for step, T, L, g, F in rows if step == 2 and g < 0), None)
        print(f"{args.case}, contact {f'on (μ = {args.friction:g})' if enabled else 'off'}: {dof} DOF, wall {wall:.1f} s, "
              f"{'completed' if ok else 'incomplete'}, {tm.iterations} Newton iterations, "
              f"{tm.factorizations} factorisations, {tm.krylov_iterations} GMRES iterations "
              f"(assembly {tm.assembly:.1f} s, factorisations {tm.factorize:.1f} s, solves "
              f"{tm.solve:.1f} s), L at the end {rows[-1][2]:.4f} mm, "
              f"min gap {rows[-1][3]:+.4f} mm, first penetration at "
              f"{'never' if first is None else f'{first:g} °C'}", flush=True)
    print(f"contact adds {100 * (runs[True][0] / runs[False][0] - 1):+.0f} % to the wall time")
    if len(walls[True]) > 2:
        print(f"per round: {', '.join(f'{100 * q:+.0f} %' for q in ratios)}; median "
              f"{100 * float(np.median(ratios)):+.0f} %")
    spent, built = runs[True][6][0], runs[False][6][1]
    own = walls[True][0] if walls[True] else runs[True][0]  # the wall of the run these are from
    print(f"time in the contact code of the run with contact: {spent:.2f} s in its evaluations "
          f"(searches, projections, pair forces) and their assembly (sparse pattern growth "
          f"included), and {built:.2f} s to build the contact surface (timed in the run without "
          f"contact, whose probe builds the same one): {100 * (spent + built) / own:.1f} % "
          f"of its wall time ({own:.1f} s)")
    off = {round(T, 6): i for T, i, f in runs[False][5]}
    touched = [(T, i, f, off.get(round(T, 6)))
               for (T, i, f), r in zip(runs[True][5], runs[True][1]) if r[4] > 0]
    if not touched:
        print("no increment carries contact force")
        return
    total = sum(i for T, i, f, o in touched)
    both = [(i, o) for T, i, f, o in touched if o is not None]
    on_both, off_both, n_both = sum(i for i, o in both), sum(o for i, o in both), len(both)
    print(f"{len(touched)} increments end with contact force: {total} Newton iterations in their "
          f"converged attempts ({total / len(touched):.1f} each); at the {n_both} temperatures the "
          f"run without contact also reached, {on_both} against its {off_both} "
          f"({on_both / max(1, off_both):.2f}×)")
    print("T (°C) | iterations with contact | factorisations | iterations without contact")
    for T, i, f, o in touched:
        print(f"{T:7.2f} | {i:3d} | {f:3d} | {'-' if o is None else o}")


def closing(args) -> None:
    args.pitch = args.pitch or 2.0
    doc = {**PARAMETRIC, "geometry": {**PARAMETRIC["geometry"], "pitch": args.pitch},
           "material": {"thermal_strain": args.convention}, "mesh": {"per_turn": args.per_turn}}
    print(f"parametric coil p = {args.pitch} mm, {args.convention}:", flush=True)
    wall, rows, dof, ok = _run(doc, echo=True)[:4]
    print(f"{dof} DOF, wall {wall:.1f} s")
    closed = [T for step, T, L, g, F in rows if step == 2 and F > 0]
    print(f"closes: {'no' if not closed else f'yes, first contact force at {closed[0]:g} °C'}")


def solid(args) -> None:
    """A short coil of the validation fiber heated to 140 °C under the default load: its length
    against its solid length N d, and the deepest penetration over the run."""
    pitch = args.pitch or 1.3
    doc = {"geometry": {"turns": args.turns, "pitch": pitch}, "loading": {"T_end": 140.0, "end": args.end},
           "mesh": {"per_turn": args.per_turn}, "contact": {"friction": args.friction}}
    cfg = config_from_dict(doc)
    print(f"coil of {args.turns:g} turns, p = {pitch} mm, d = {cfg.geometry.fiber_diameter} mm, "
          f"{args.end} end, load {cfg.loading.load} N, {cfg.loading.T0:g} -> 140 °C, friction "
          f"μ = {args.friction:g}:", flush=True)
    wall, rows, dof, ok = _run(doc, echo=True)[:4]
    solid_length = args.turns * cfg.geometry.fiber_diameter
    heat = [r for r in rows if r[0] == 2]
    print(f"{dof} DOF, wall {wall:.1f} s, {'completed' if ok else 'incomplete'}")
    print(f"L at {heat[-1][1]:g} °C: {heat[-1][2]:.4f} mm (solid length N d = {solid_length:.4f} mm, "
          f"{100 * (heat[-1][2] / solid_length - 1):+.2f} %); deepest penetration over the run "
          f"{-1e3 * min(0.0, min(r[3] for r in heat)):.2f} µm; contact force at the end {heat[-1][4]:.3f} N")


def cycle(args) -> None:
    """The paper's parametric coil heated to 138 °C (its turns close up) and cooled back to its
    T0 in the same 5 °C increments, frictionless and with friction μ: the hysteresis loop's width, the largest difference
    between the cooling and the heating branch's length at the same temperature, and the length
    it is left with."""
    mus = (0.0, args.friction) if args.friction > 0 else (0.0,)
    for mu in mus:
        # T_end = T0 + 23 steps: the cooling branch steps through the heating branch's temperatures
        doc = {**PARAMETRIC, "loading": {**PARAMETRIC["loading"], "cycle": True, "T_end": 138.0,
                                         "temperature_step": 5.0},
               "mesh": {"per_turn": args.per_turn}, "contact": {"friction": mu}}
        print(f"parametric coil, 23 -> 138 -> 23 °C, friction μ = {mu:g}:", flush=True)
        wall, rows, dof, ok, tm, steps = _run(doc)
        heat = {round(T, 6): L for step, T, L, g, F in rows if step == 2}
        cool = {round(T, 6): L for step, T, L, g, F in rows if step == 3}
        both = sorted(set(heat) & set(cool))
        width = [(cool[T] - heat[T], T) for T in both]
        w, Tw = max(width, key=lambda d: abs(d[0])) if width else (math.nan, math.nan)
        L0 = next(L for step, T, L, g, F in rows if step == 1)
        print(f"  {dof} DOF, wall {wall:.1f} s, {'completed' if ok else 'incomplete'}, "
              f"{tm.iterations} Newton iterations, {tm.factorizations} factorisations")
        print(f"  loop width (L cooling - L heating at the same T) {1e3 * w:+.2f} µm at {Tw:g} °C "
              f"({100 * w / L0:+.3f} % of the loaded length {L0:.4f} mm); back at "
              f"{rows[-1][1]:g} °C: L {rows[-1][2]:.4f} mm ({1e3 * (rows[-1][2] - L0):+.2f} µm)")
        print("  T (°C) | L heating (mm) | L cooling (mm) | contact force heating / cooling (N)")
        Fh = {round(T, 6): F for step, T, L, g, F in rows if step == 2}
        Fc = {round(T, 6): F for step, T, L, g, F in rows if step == 3}
        for T in both:
            print(f"  {T:7.2f} | {heat[T]:.5f} | {cool[T]:.5f} | {Fh[T]:.4f} / {Fc[T]:.4f}")


def compression(args) -> None:
    forces = [0.05 * k for k in range(1, 21)] + [1.5, 2.0, 3.0]
    t0 = time.perf_counter()
    pitch = args.pitch or 1.3
    rows = coil_compression(forces, pitch=pitch, turns=args.turns)
    Nd = args.turns * 1.0
    print(f"coil p = {pitch} mm, {args.turns} turns, guided end, 23 °C; N d = {Nd:.4f} mm")
    print("P (N) | L (mm) | L - N d (% of d) | contact force (N) | min gap (mm)")
    for r in rows:
        print(f"{r.force:5.2f} | {r.length:.5f} | {100 * (r.length - Nd):+6.2f} | {r.contact_force:.4f} | "
              f"{r.min_gap:+.5f}")
    print(f"wall {time.perf_counter() - t0:.1f} s")


def tangent(args) -> None:
    """The pair kernels' cost on two straight fibers (hex20, d = 1 mm, 1 mm long) pressed 15 µm
    into each other: one contact evaluation with forces only and with forces and tangents, the
    shortest of --repeat, on all cores (numba threads); the difference over the pairs is what a
    pair's tangent costs (its kernel and the evaluation's tangent array). With friction the
    fibers are anchored and then slid 3 µm along each other: the shallow points slip, the deep
    ones stick."""
    from tcpa.fem.contact import Contact, outer_surface
    from tcpa.mesh import ElementBlock, swept_mesh
    from tcpa.geometry import Straight

    m = swept_mesh(Straight(1.0), 0.5, 2, 0.0, args.around, 1, 4, "hex20")
    n1 = len(m.nodes)
    nodes = np.vstack([m.nodes, m.nodes + [0.985, 0.0, 0.0]])
    blocks = [ElementBlock(b.kind, b.connectivity + k * n1, b.annulus, b.core)
              for k in (0, 1) for b in m.blocks]
    ends = np.concatenate([m.node_groups["top"], m.node_groups["bottom"]])
    surf = outer_surface(nodes, blocks, np.concatenate([ends, ends + n1]),
                         np.concatenate([m.node_param] * 2), np.repeat([0, 1], n1))
    c = Contact(surf, 1e4, exclusion=1e9, search=0.1, smoothing=1e-3, friction=args.friction)
    history = None
    if args.friction > 0:  # anchors where the points are, then slid 3 µm: some stick, some slip
        history = c.commit(nodes, None)
        nodes = nodes + np.where(np.arange(len(nodes))[:, None] < n1, 0.0, [0.0, 0.0, 3e-3])
    for want in (False, True):
        c.evaluate(nodes, want, history)  # compiled, candidates listed
    best = {}
    for want in (False, True):
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            r = c.evaluate(nodes, want, history)
            times.append(time.perf_counter() - t0)
        best[want] = min(times)
    na = len(r.sf)
    slip = f", {int(r.slip.sum())} of them slipping" if args.friction > 0 else ""
    print(f"{na} active pairs (μ = {args.friction:g}{slip}), {r.Ke.shape[1]}x{r.Ke.shape[2]} per pair; "
          f"evaluation {1e3 * best[False]:.2f} ms with forces, {1e3 * best[True]:.2f} ms with tangents: "
          f"the tangents {1e6 * (best[True] - best[False]) / na:.1f} µs per pair")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["hertz", "cost", "closing", "compression", "solid", "cycle",
                                       "tangent"])
    ap.add_argument("--turns", type=float, default=None, help="compression: 2.25, solid: 3")
    ap.add_argument("--end", default="paper", choices=["paper", "guided"])
    ap.add_argument("--around", type=int, default=None, help="hertz: 128, tangent: 64")
    ap.add_argument("--repeat", type=int, default=20, help="tangent: the shortest of this many")
    ap.add_argument("--rings", type=int, default=16)
    ap.add_argument("--grading", type=float, default=0.9, help="section grading towards the contact line")
    ap.add_argument("--loads", default="0.25,0.5,1,2", help="line loads, N/mm")
    ap.add_argument("--case", default="parametric", choices=["validation", "parametric"])
    ap.add_argument("--per-turn", type=int, default=8)
    ap.add_argument("--convention", default="integral", choices=["integral", "secant"])
    ap.add_argument("--pitch", type=float, default=None, help="mm (closing: 2.0, compression: 1.3)")
    ap.add_argument("--friction", type=float, default=None, help="μ (solid, cost: 0; cycle: 0.3)")
    ap.add_argument("--rounds", type=int, default=1,
                    help="cost: crossed side-by-side rounds, each with its own ratio (and their median)")
    ap.add_argument("--one-after-the-other", action="store_true",
                    help="cost: run the two cases one after the other (default: side by side, one "
                         "thread each)")
    args = ap.parse_args()
    if args.friction is None:
        args.friction = 0.3 if args.what == "cycle" else 0.0
    print(f"cores: {os.cpu_count()}")
    if args.around is None:
        args.around = 64 if args.what == "tangent" else 128
    if args.turns is None:
        args.turns = 3.0 if args.what == "solid" else 2.25
    {"hertz": hertz, "cost": cost, "closing": closing, "compression": compression,
     "solid": solid, "cycle": cycle, "tangent": tangent}[args.what](args)


if __name__ == "__main__":
    main()
