"""Command line: `tcpa run [CONFIG] [-o DIR]`, `tcpa study`, `tcpa map`, `tcpa optimize`,
`tcpa view DIR`, `tcpa config --default`."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from .config import ConfigError, config_warnings, default_config, default_toml, load_config

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tcpa", description="Simulate twisted and coiled polymer actuators.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one case (the paper's validation coil by default)")
    r.add_argument("config", nargs="?", help="TOML config file (default: the built-in validation case)")
    r.add_argument("-o", "--output", default="results", help="output folder (default: ./results)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    r.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in the output folder from its last converged increment")
    e = sub.add_parser("export-inp", help="write the model as an Abaqus / CalculiX input deck")
    e.add_argument("config", nargs="?", help="TOML config file (default: the built-in case)")
    e.add_argument("-o", "--output", default="model.inp", help="deck to write (default: model.inp)")
    st = sub.add_parser("study", help="run one of the paper's studies (or your own study file) in parallel")
    st.add_argument("name", help="validation, chirality, partitions, twist, anisotropy, cte, core-shell, "
                    "load_stroke, isometric, all, or a study .toml file")
    st.add_argument("-o", "--output", default="studies", help="output folder (default: ./studies)")
    st.add_argument("--show", action="store_true", help="print the study file and stop")
    st.add_argument("--workers", type=int, default=None, help="local Dask workers (default: one per core, "
                    "at most one per variant)")
    st.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler to use "
                    "instead of a local cluster (its workers need not share this disk: results come "
                    "back through Dask)")
    st.add_argument("--connect-timeout", type=float, default=30.0, metavar="SECONDS",
                    help="how long to wait for --scheduler (or --cluster's first job) and its first worker "
                    "(default 30)")
    _queue_options(st)
    st.add_argument("--no-fields", action="store_true", help="do not bring the variants' field files "
                    "(fields.xdmf/.h5) back: smaller transfers")
    st.add_argument("--variant-timeout", type=float, default=None, metavar="SECONDS",
                    help="stop a variant's run as failed after this much wall time (its converged "
                    "increments are kept and it resumes when the study is run again)")
    st.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a config value in every variant (TOML value), e.g. mesh.per_turn=8")
    dr = sub.add_parser("drive", help="drive the muscle electrically in time ([drive]): temperature, "
                        "stroke or force, power, efficiency")
    dr.add_argument("config", nargs="?", help="TOML config file with a [drive] section (default: the "
                    "built-in case and drive)")
    dr.add_argument("-o", "--output", default="drive", help="output folder (default: ./drive)")
    dr.add_argument("--sweep", action="store_true", help="also sweep the square wave's frequency "
                    "(drive.sweep_range, sweep_points): sweep.csv and the -3 dB frequency")
    dr.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    ca = sub.add_parser("calibrate", help="fit material parameters to measured curves (a calibration file)")
    ca.add_argument("file", help="calibration .toml ([calibrate], [base], [[curve]]: docs/calibration.md)")
    ca.add_argument("-o", "--output", default="calibration", help="output folder (default: ./calibration)")
    ca.add_argument("--max-evaluations", type=int, default=60, help="at most this many residual "
                    "evaluations (each a model run per curve; default 60)")
    ca.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    for name, what in (("map", "run a design map: every design of a grid on the periodic cell, in parallel"),
                       ("optimize", "search a map file's [optimize] table for the best design, then "
                        "check it as a full coil")):
        m = sub.add_parser(name, help=what)
        m.add_argument("map", help="twist-index, pitch, or a map .toml file")
        m.add_argument("-o", "--output", default="maps", help="output folder (default: ./maps)")
        m.add_argument("--show", action="store_true", help="print the map file and stop")
        m.add_argument("--workers", type=int, default=None, help="local Dask workers (default: one per core)")
        m.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler (its "
                       "workers need not share this disk)")
        m.add_argument("--connect-timeout", type=float, default=30.0, metavar="SECONDS",
                       help="how long to wait for --scheduler (or --cluster's first job) and its first "
                       "worker (default 30)")
        _queue_options(m)
    v = sub.add_parser("view", help="render a result folder's coil, undeformed and heated (PNG)")
    v.add_argument("folder", metavar="DIR", help="a result folder (tcpa run's)")
    v.add_argument("--at", type=float, default=None, metavar="T",
                   help="show the increment nearest this temperature (°C; default: the last)")
    v.add_argument("--color", default="displacement",
                   choices=["displacement", "annulus", "contact_pressure"],
                   help="colour by the axial displacement (default), the annulus or the contact pressure")
    v.add_argument("-o", "--output", default=None, metavar="FILE.png",
                   help="picture to write (default: DIR/coil.png)")
    c = sub.add_parser("config", help="print a config")
    g = c.add_mutually_exclusive_group(required=True)
    g.add_argument("--default", action="store_true", help="the default config, with comments")
    g.add_argument("--check", metavar="CONFIG", help="validate a config file and print it resolved")
    return p


def _queue_options(p: argparse.ArgumentParser) -> None:
    q = p.add_argument_group("batch queue (dask-jobqueue; what is not given comes from its "
                             "configuration, ~/.config/dask/jobqueue.yaml)")
    q.add_argument("--cluster", choices=["slurm", "pbs"], default=None,
                   help="run the workers as SLURM or PBS jobs (pip install 'tcpa[cluster]')")
    q.add_argument("--cores", type=int, default=None, help="cores per job (one worker per core)")
    q.add_argument("--memory", default=None, help="memory per job, e.g. 8GB")
    q.add_argument("--walltime", default=None, help="walltime per job, e.g. 01:00:00")
    q.add_argument("--jobs", type=int, default=4, help="at most this many jobs at once (default 4; "
                   "the cluster adapts from one job to this as work waits)")
    q.add_argument("--queue", default=None, help="partition (SLURM) or queue (PBS)")
    q.add_argument("--account", default=None, help="account to charge")
    q.add_argument("--interface", default=None, help="network interface of the jobs, e.g. ib0")


def _jobqueue(args):
    """The --cluster options as a tcpa.studies.JobQueue, or None."""
    if args.cluster is None:
        given = [o for o in ("cores", "memory", "walltime", "queue", "account", "interface")
                 if getattr(args, o) is not None]
        if given:
            raise ConfigError(f"--{given[0]}", getattr(args, given[0]), "only with --cluster slurm|pbs")
        return None
    from .studies.clusters import JobQueue

    return JobQueue(args.cluster, args.cores, args.memory, args.walltime, args.jobs, args.queue,
                    args.account, args.interface)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "config":
            if args.default:
                sys.stdout.write(default_toml())
                return 0
            from .config import to_toml

            sys.stdout.write(to_toml(load_config(args.check)))
            return 0
        if args.command == "study":
            return _study(args)
        if args.command in ("map", "optimize"):
            return _map(args)
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "view":
            return _view(args)
        cfg = load_config(args.config) if args.config else default_config()
    except ConfigError as exc:
        print(f"tcpa: error: {exc}", file=sys.stderr)
        return 2
    if args.command == "drive":
        return _drive(args, cfg)
    if args.command == "export-inp":
        from .export import check_exportable, write_inp
        from .fem.model import build_model

        try:
            check_exportable(cfg)
        except ConfigError as exc:
            print(f"tcpa: error: {exc}", file=sys.stderr)
            return 2
        path = write_inp(build_model(cfg), args.output)
        print(f"tcpa: wrote {path}")
        return 0
    for line in config_warnings(cfg):
        print(f"tcpa: warning: {line}", file=sys.stderr)
    from .results import ResumeError
    from .simulation import run
    from .solve.stepping import StepFailure

    _sigterm_as_interrupt()
    try:
        result = run(cfg, Path(args.output), progress=not args.quiet, resume=args.resume)
    except ResumeError as exc:
        print(f"tcpa: error: {exc}", file=sys.stderr)
        return 2
    except StepFailure as exc:
        print(f"tcpa: error: {exc}; the converged increments are in {args.output}/", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"tcpa: interrupted; the converged increments are in {args.output}/", file=sys.stderr)
        return 130
    s = result.summary
    heat = result.curve[result.curve["step"] == 2]
    at = (f"force at {cfg.loading.T_end:g} °C: {float(heat['force'].iloc[-1]):.4g} N"
          if cfg.loading.mode == "isometric"
          else f"stroke at {cfg.loading.T_end:g} °C: {float(heat['stroke_percent'].iloc[-1]):.3f} %")
    print(f"tcpa: done in {s['timings_s']['total']:.1f} s; {at}; results in {args.output}/")
    return 0


def _view(args) -> int:
    """`tcpa view DIR`: DIR/coil.png (or -o) from the folder's fields (tcpa.render)."""
    from .render import RenderUnavailable, render_coil
    from .results import load

    folder = Path(args.folder)
    try:
        result = load(folder)
    except FileNotFoundError as exc:
        print(f"tcpa: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.output) if args.output else folder / "coil.png"
    try:
        render_coil(result, out, at=args.at, color=args.color)
    except RenderUnavailable as exc:
        print(f"tcpa: error: {exc}", file=sys.stderr)
        return 1
    except (ValueError, OSError) as exc:
        print(f"tcpa: error: {exc}", file=sys.stderr)
        return 2
    print(f"tcpa: wrote {out}")
    return 0


def _sigterm_as_interrupt() -> None:
    """SIGTERM ends a run or study as cleanly as Ctrl-C."""

    def _terminate(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _terminate)


def _overrides(items: list[str]) -> dict:
    import tomllib

    out: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        section, dot, name = key.strip().partition(".")
        if not sep or not dot or not section or not name:
            raise ConfigError("--set", item, "must be SECTION.KEY=VALUE, e.g. mesh.per_turn=8")
        try:
            parsed = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value.strip()  # a bare word: a string
        out.setdefault(section, {})[name] = parsed
    return out


def _study(args) -> int:
    from .results.progress import StudyProgress
    from .studies import STUDIES, load_study, run_studies, study_text

    names = STUDIES if args.name == "all" else [args.name]
    if args.show:
        for n in names:
            sys.stdout.write(study_text(n))
        return 0
    if args.variant_timeout is not None and not args.variant_timeout > 0:
        print(f"tcpa: error: --variant-timeout = {args.variant_timeout:g}: must be > 0 seconds",
              file=sys.stderr)
        return 2
    extra = _overrides(args.set)
    studies = [load_study(n, extra) for n in names]  # every variant validated before anything runs
    jobqueue = _jobqueue(args)

    _sigterm_as_interrupt()
    failed = 0
    try:
        res = run_studies(studies, Path(args.output), extra, args.workers, args.scheduler,
                          log=StudyProgress(),  # a live bar on a terminal, else plain lines
                          variant_timeout=args.variant_timeout, fields=not args.no_fields,
                          connect_timeout=args.connect_timeout, jobqueue=jobqueue)
        failed = sum(r["status"] == "failed" for by_variant in res.values() for r in by_variant.values())
    except KeyboardInterrupt:
        print(f"tcpa: interrupted; finished variants are kept in {args.output}/ and the study resumes "
              "where it stopped when run again", file=sys.stderr)
        return 130
    return 3 if failed else 0


def _drive(args, cfg) -> int:
    """`tcpa drive`: the model's curve once (heating and cooling), then the heat balance in time."""
    from .heating import run_drive
    from .solve.stepping import StepFailure

    if cfg.model.kind == "fiber":
        print("tcpa: error: model.kind = 'fiber': tcpa drive drives a coil ('coil' or 'periodic')",
              file=sys.stderr)
        return 2
    for line in config_warnings(cfg):
        print(f"tcpa: warning: {line}", file=sys.stderr)
    _sigterm_as_interrupt()
    try:
        res = run_drive(cfg, Path(args.output), with_sweep=args.sweep, progress=not args.quiet,
                        warn=lambda m: print(f"tcpa: warning: {m}", file=sys.stderr))
    except StepFailure as exc:
        print(f"tcpa: error: the model's curve did not converge ({exc})", file=sys.stderr)
        return 3
    except ConfigError as exc:
        print(f"tcpa: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tcpa: interrupted", file=sys.stderr)
        return 130
    s = res.summary
    amp = (f", stroke amplitude {s['stroke_amplitude_percent']:.3g} %" if "stroke_amplitude_percent" in s
           else f", force amplitude {s['force_amplitude_N']:.3g} N" if "force_amplitude_N" in s else "")
    print(f"tcpa drive: τ = {s['time_constant_s']:.3g} s, T up to {s['T_max_C']:.4g} °C" + amp
          + f", efficiency {s['efficiency']:.3g}; {args.output}/drive.csv, drive.png, drive.json")
    return 0


def _calibrate(args) -> int:
    """`tcpa calibrate`: the file and its curves checked before anything runs."""
    from .calibration import calibrate, load_calibration

    spec = load_calibration(args.file)
    if args.max_evaluations < 1:
        raise ConfigError("--max-evaluations", args.max_evaluations, "must be >= 1")
    _sigterm_as_interrupt()
    try:
        fit = calibrate(spec, Path(args.output), max_nfev=args.max_evaluations,
                        log=None if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True)))
    except KeyboardInterrupt:
        print("tcpa: interrupted (nothing written)", file=sys.stderr)
        return 130
    print(f"tcpa calibrate {spec.name}: {fit['status']}; "
          + ", ".join(f"{k} = {p['value']:.5g} ± {p['std']:.2g}" for k, p in fit["parameters"].items())
          + f"; {args.output}/fit.json, fit.png, fitted.toml")
    return 0 if fit["success"] else 3


def _map(args) -> int:
    """`tcpa map` and `tcpa optimize`: the map file checked (its [optimize] table too) before
    anything runs or is written."""
    from .maps import load_map, map_text, run_map
    from .maps.search import OptimizeSpec, run_optimize
    from .results.progress import StudyProgress

    if args.show:
        sys.stdout.write(map_text(args.map))
        return 0
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", args.workers, "must be >= 1")
    spec = load_map(args.map)
    if args.command == "optimize":
        OptimizeSpec(spec)
    jobqueue = _jobqueue(args)
    _sigterm_as_interrupt()
    try:
        if args.command == "map":
            res = run_map(spec, Path(args.output), args.workers, args.scheduler,
                          log=StudyProgress(label="tcpa map"), connect_timeout=args.connect_timeout,
                          jobqueue=jobqueue)
            failed = int((res.table["status"] == "failed").sum())
            return 3 if failed else 0
        out = run_optimize(spec, Path(args.output), args.workers, args.scheduler,
                           log=lambda m: print(m, file=sys.stderr, flush=True),
                           connect_timeout=args.connect_timeout, jobqueue=jobqueue)
        full = out["full_coil"]
        check = (f"{full.get(out['objective'], float('nan')):.5g}" if full["status"] == "done"
                 else f"{full['status']} ({full['error']})")
        print(f"tcpa optimize: {out['objective']} = {out['cell'].get(out['objective']):.5g} at "
              + ", ".join(f"{k} = {v:.5g}" for k, v in out["variables"].items())
              + f"; as a {full['turns']:g}-turn coil: {check}; {Path(args.output) / spec.name}/optimize.md")
        return 0 if out["full_coil"]["status"] == "done" else 3
    except KeyboardInterrupt:
        print(f"tcpa: interrupted; finished designs are kept in {args.output}/ (designs.jsonl) and the "
              "map resumes where it stopped when run again", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
