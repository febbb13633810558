"""The ``mmb-lite`` command line.

Exit codes: 0 done (converged or not), 2 bad input (one ``error: ...`` line on stderr, no
traceback), 1 internal failure or non-finite physics (with the traceback or the message).
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from . import __version__
from .errors import ScenarioError, SimulationError


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's one ``error:`` line (its control characters escaped) for a
    bad flag or value, instead of a usage block and a second line."""

    def error(self, message: str):
        from .errors import _oneline

        self.exit(2, f"error: {_oneline(self.prog)}: {_oneline(message)} (see {_oneline(self.prog)} --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="mmb-lite",
        description="Motor Map Behaviors with an adaptive reward function on a CNN-CPG hexapod.",
        epilog="Start with: mmb-lite run scenarios/paper_exp1.toml --plots",
    )
    p.add_argument("--version", action="version", version=f"mmb-lite {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser("run", help="run a scenario's experiment and write its run directory")
    r.add_argument("scenario", nargs="?", help="scenario TOML file (optional with --resume)")
    r.add_argument("--resume", metavar="RUNDIR",
                   help="continue the interrupted or killed run in RUNDIR from its last complete cycle")
    r.add_argument("--backend", help="physics backend (planar, dart, or a plugin's name)")
    r.add_argument("--seed", type=int, help="root seed (default: the scenario's)")
    r.add_argument("--out", help="run directory (default runs/<name>-<backend>-<seed>/)")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, e.g. --set learner.beta=0.3 (repeatable)")
    r.add_argument("--plots", action="store_true", help="draw the figures into the run directory")
    r.add_argument("--quiet", action="store_true", help="no progress bar")

    v = sub.add_parser("validate", help="check a scenario file and print it resolved")
    v.add_argument("scenario")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    v.add_argument("--backend", help="also check this backend's table")

    sub.add_parser("plugins", help="list every plugin group, name, provider and parameters")

    pl = sub.add_parser("plot", help="(re)draw the figures of a run directory")
    pl.add_argument("rundir")

    c = sub.add_parser("compare", help="run two backends on the same command stream; plot the paths and their divergence")
    c.add_argument("scenario")
    c.add_argument("--backends", nargs=2, default=["planar", "dart"], metavar="NAME")
    c.add_argument("--seconds", type=float, default=30.0, help="about this much simulated time")
    c.add_argument("--seed", type=int)
    c.add_argument("--out", default="runs/compare", help="folder for compare.png and compare.json")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    w = sub.add_parser("walk", help="draw the robot walking: snapshots, footfall pattern, a GIF")
    w.add_argument("scenario")
    w.add_argument("--backend")
    w.add_argument("--seconds", type=float, default=4.0)
    w.add_argument("--steer", type=float, default=0.0, help="constant steering in [-1, 1] (1 = turn left in place)")
    w.add_argument("--gif", action="store_true", help="also write walk.gif")
    w.add_argument("--out", default="runs/walk")
    w.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    an = sub.add_parser("animate", help="animate a run's learning: per cycle the evaluation path and the probability vector")
    an.add_argument("rundir", help="a run directory (planar or dart, finished or interrupted)")
    an.add_argument("--out", help="output file, .gif (default RUNDIR/learning.gif) or .mp4 (needs ffmpeg: on PATH or the [course] extra)")
    an.add_argument("--fps", type=float, default=2.0, help="frames (cycles) per second, 0.01 to 100 (default 2)")

    co = sub.add_parser("course", help="the course: write the lessons as Jupyter notebooks")
    co_sub = co.add_subparsers(dest="course_command", metavar="WHAT", required=True)
    nb = co_sub.add_parser("notebooks", help="write one unexecuted .ipynb per lesson (needs the [course] extra)")
    nb.add_argument("out", help="folder for the notebooks")
    nb.add_argument("--lessons", help="the lessons' folder (default: tutorials/ of this checkout)")
    nb.add_argument("--force", action="store_true", help="replace notebooks and scenarios that differ from what "
                    "this writes (never a link or a FIFO)")
    _add_study_parsers(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        scen = sorted(Path("scenarios").glob("*.toml"))
        if scen:
            print("\nscenarios here: " + ", ".join(str(p) for p in scen))
        print("lessons: tutorials/01_cnn_cell.py ... (see tutorials/README.md)")
        return 0
    try:
        return _COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"error: the simulation failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        where = getattr(exc, "rundir", None)
        from .errors import _oneline

        print("interrupted" + (f"; continue with: mmb-lite run --resume {_oneline(where)}" if where else ""),
              file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)
    except (OSError, UnicodeError, RecursionError, MemoryError) as exc:
        # the last net under the edges (which turn these into ScenarioError themselves):
        # what the operating system or the input refused is bad input, one line, exit 2
        print(f"error: {_os_error(exc)}", file=sys.stderr)
        return 2
    except Exception:
        traceback.print_exc()
        return 1


def _os_error(exc: BaseException) -> str:
    """One line for an OS error (naming its paths and the system's reason) or for input the
    interpreter could not take (undecodable text, nesting too deep, too large)."""
    from .errors import _oneline

    if isinstance(exc, OSError):
        paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
        where = " -> ".join(p if len(p) <= 200 else p[:200] + "..." for p in paths)
        return _oneline(f"{where}: {exc.strerror or exc}" if where else f"{exc.strerror or exc}")
    if isinstance(exc, UnicodeError):
        return _oneline(f"input that is not valid text ({type(exc).__name__}: {str(exc)[:120]})")
    if isinstance(exc, RecursionError):
        return "input nested too deeply to be read"
    return "input too large to be read (out of memory)"


def _nonempty(value: str, what: str, expected: str) -> str:
    """A path argument; ``''`` (which ``Path`` would read as the current folder) is an error."""
    if not value.strip():
        raise ScenarioError(what, "", f"expected {expected}, got an empty string")
    return value


def _load(args):
    from .scenario import load

    sc = load(_nonempty(args.scenario, "SCENARIO", "a scenario file"), overrides=args.overrides)
    if getattr(args, "backend", None) is not None:
        _nonempty(args.backend, "--backend", "a backend name")
        from .plugins import registry

        registry().load("backends", args.backend, "--backend", "")
        sc.backend_params(args.backend)
    return sc


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so a run records ``interrupted`` on its way out."""

    signum = 15


def _on_sigterm(signum, frame):
    raise Terminated()


def _resolved_text(args) -> str:
    """The scenario text a run with these arguments would save (for --resume checks)."""
    from .experiment import resolve

    sc = _load(args)
    return resolve(sc, args.backend, args.seed).to_toml()


def cmd_run(args) -> int:
    import signal

    from .experiment import Experiment, resume
    from .runlog import RunDirError, RunWriter, read_run
    from .scenario import check_seed

    if args.seed is not None:
        check_seed(args.seed, "--seed")
    if args.out is not None and not args.out.strip():
        raise ScenarioError("--out", "", "expected a directory path, got an empty string")
    if args.resume is not None:
        if args.out is not None:
            raise ScenarioError("--out", "", "not with --resume (a resumed run stays in its directory)")
        if not args.scenario and (args.overrides or args.seed is not None or args.backend):
            flag = "--seed" if args.seed is not None else "--backend" if args.backend else "--set"
            raise ScenarioError(flag, "", "not with --resume alone: a resumed run keeps the scenario, seed and "
                                "backend it was started with (resume without it, or name the scenario to check them)")
        if not args.resume.strip():
            raise ScenarioError("--resume", "", "expected a run directory, got an empty string")
        out = Path(args.resume)
        rec = read_run(out, load_arrays=False)
        if rec.status == "finished":
            print(f"{out}: the run has finished ({len(rec.cycles)} cycles); nothing to resume")
            return 0
        if rec.live:
            raise RunDirError(f"--resume {out}", "the run is live (its process still holds the lock)")
        if args.scenario or args.overrides or args.seed is not None or args.backend:
            if _resolved_text(args) != rec.scenario_body:
                raise ScenarioError(f"--resume {out}", "", "this scenario (with the given --seed/--backend/--set) "
                                    "is not the one the run was started with; resume without them")
        from .errors import _oneline

        print(f"resuming {_oneline(out)} after cycle {len(rec.cycles)} ({rec.status})", file=sys.stderr)
        units = rec.scenario().reward.units
        run = lambda: resume(out, quiet=args.quiet)         # noqa: E731
    else:
        if not args.scenario:
            raise ScenarioError("run", "", "expected a scenario file (or --resume RUNDIR)")
        sc = _load(args)
        backend = args.backend or sc.meta.backend
        seed = sc.meta.seed if args.seed is None else args.seed
        out = Path(args.out) if args.out is not None else Path("runs") / f"{sc.name}-{backend}-{seed}"
        from .runlog import check_replaceable

        check_replaceable(out, "--out" if args.out is not None else "run directory")   # before any work
        exp = Experiment(sc, backend=backend, seed=seed)
        units = sc.reward.units
        _warn_if_long(sc, backend)
        writer = RunWriter.create(out, exp.resolved_scenario().to_toml(),
                                  flag="--out" if args.out is not None else "run directory")
        if writer.took_over:
            from .errors import _oneline

            print(_oneline(f"note: {out} was left by process {writer.took_over.get('pid')} on "     # read from .lock
                           f"{writer.took_over.get('host')}, which is gone; its run is replaced"), file=sys.stderr)
        run = lambda: exp.run(writer=writer, quiet=args.quiet)   # noqa: E731
    if args.plots:                                   # a user's figure there: refused before the run, not after
        from .files import check_outputs
        from .runlog import DRAWN

        check_outputs(out, {n: w for n, w in DRAWN.items() if w == "a figure"})
    old = signal.signal(signal.SIGTERM, _on_sigterm) if _main_thread() else None
    try:
        summary = run()
    except KeyboardInterrupt as exc:
        exc.rundir = out
        raise
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
    if summary["converged"]:
        w = summary["winner"]
        print(f"converged after {summary['cycles']} cycles: k = {w} {tuple(summary['winner_alpha'])} "
              f"({_formula(summary, units)})")
    else:
        print(f"not converged after {summary['cycles']} cycles; "
              f"max p = {max(summary['probabilities']):.3f}")

    print(f"successful instantiations: {summary['successful']}; "
          f"sim {summary['sim_time_s']:.0f} s, wall {summary['wall_time_s']:.1f} s")
    if args.plots:
        from .viz import figures

        for path in figures.draw_run(out):
            print(f"wrote {path}")
    print(f"run directory: {out}")
    return 0


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _formula(summary: dict, units) -> str:
    from .learning.reward import RewardSet

    rs = RewardSet(units, summary["instantiations"])
    return rs.formula(summary["winner"] - 1)


#: simulated seconds per wall second of paper_exp1 runs on the 2-core machine of
#: docs/reproduction.md (planar: 19413 s simulated in 29.7 s, seed 1; dart: median 6999 s
#: in 272 s); only for the "this will take long" notice
_SPEED = {"planar": 650.0, "dart": 25.0}


def _warn_if_long(sc, backend: str) -> None:
    """One line with the estimated simulated and wall time when a run may take > 1 h.

    A decision (a turn and one stride) takes about two leg cycles of simulated time
    (paper_exp1: 881 s for 400 decisions and a 25 s evaluation); every cycle may run."""
    p = sc.protocol
    sim = p.max_cycles * (p.epochs * p.leg_cycles_per_epoch * 2.1 * sc.cpg.cycle_s + p.t_max_s)
    speed = _SPEED.get(backend)
    if speed is None or sim / speed <= 3600:
        return
    print(f"note: this run may take up to about {sim / speed / 3600:.1f} h of wall time "
          f"({sim / 3600:.0f} h simulated if all {p.max_cycles} cycles run); going on", file=sys.stderr)


def cmd_validate(args) -> int:
    sc = _load(args)
    sys.stdout.write(sc.to_toml())
    from .errors import _oneline

    print(f"# {_oneline(args.scenario)}: valid", file=sys.stderr)
    return 0


def cmd_plugins(args) -> int:
    from .plugins import GROUPS, registry

    reg = registry()
    for group in GROUPS:
        print(f"[mmb_lite.{group}]")
        for name in reg.names(group):
            info = reg.info(group, name)
            cls = reg.load(group, name)
            doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
            print(f"  {name:<18} {info.target}  ({info.distribution})")
            if doc:
                print(f"      {doc}")
            for prm in getattr(cls, "PARAMS", ()):
                default = "required" if prm.required else repr(prm.default)
                print(f"      {prm.name} = {default}  # {prm.describe()}: {prm.doc}")
        print()
    return 0


def cmd_plot(args) -> int:
    from .runlog import read_run
    from .viz import figures

    rundir = Path(_nonempty(args.rundir, "RUNDIR", "a run directory"))
    rec = read_run(rundir)                   # refuses a corrupt, truncated or mixed directory
    if rec.status != "finished" and rec.cycles:
        from .errors import _oneline

        print(f"note: {_oneline(rundir)}: {rec.status} after cycle {len(rec.cycles)}; drawing what exists", file=sys.stderr)
    for path in figures.draw_run(rundir, record=rec):
        print(f"wrote {path}")
    return 0


def _seconds(value: float, flag: str, high: float) -> None:
    if not 0.1 <= value <= high:
        raise ScenarioError(flag, "", f"expected seconds of simulated time in [0.1, {high:g}], got {value}")


def cmd_compare(args) -> int:
    import json

    from .compare import compare_backends, summary
    from .plugins import registry
    from .files import check_outputs, write_output
    from .viz import figures

    sc = _load(args)
    _seconds(args.seconds, "--seconds", 3600.0)
    if args.seed is not None:
        from .scenario import check_seed

        check_seed(args.seed, "--seed")
    for name in args.backends:
        registry().load("backends", name, "--backends", "")
    if not args.out.strip():
        raise ScenarioError("--out", "", "expected a directory path, got an empty string")
    out = Path(args.out)
    check_outputs(out, {"compare.json": "a comparison", "compare.png": "a figure"})
    result = compare_backends(sc, tuple(args.backends), args.seconds, args.seed)
    s = summary(result)
    write_output(out / "compare.json", (json.dumps(s, indent=2) + "\n").encode(), "a comparison")
    path = figures.comparison(result, out / "compare.png")
    print(json.dumps(s, indent=2))
    print(f"wrote {path}")
    return 0


def cmd_walk(args) -> int:
    from .files import check_outputs
    from .viz import walk

    sc = _load(args)
    _seconds(args.seconds, "--seconds", 600.0)
    if not -1.0 <= args.steer <= 1.0:
        raise ScenarioError("--steer", "", f"expected a number in [-1, 1], got {args.steer}")
    if not args.out.strip():
        raise ScenarioError("--out", "", "expected a directory path, got an empty string")
    out = Path(args.out)
    backend = args.backend or sc.meta.backend
    check_outputs(out, {f"walk-{backend}.png": "a figure", **({f"walk-{backend}.gif": "an animation"} if args.gif else {})})
    rec = walk.record_walk(sc, backend, args.seconds, args.steer)
    print(f"wrote {walk.walk_figure(rec, out / f'walk-{backend}.png')}")
    if args.gif:
        from .viz import animate

        print(f"wrote {animate.walk_gif(rec, out / f'walk-{backend}.gif')}")
    return 0


def cmd_animate(args) -> int:
    from .files import check_outputs
    from .viz import animate

    _nonempty(args.rundir, "RUNDIR", "a run directory")
    if args.out is not None and args.out.strip():        # a user's file there: refused before any frame
        check_outputs(Path(args.out).parent, {Path(args.out).name: "an animation"})
    print(f"wrote {animate.write(args.rundir, args.out, args.fps)}")
    return 0


def cmd_course(args) -> int:
    from . import course

    for path in course.write_notebooks(args.out, args.lessons, force=args.force):
        print(f"wrote {path}")
    return 0


_COMMANDS = {"run": cmd_run, "validate": cmd_validate, "plugins": cmd_plugins, "plot": cmd_plot,
             "compare": cmd_compare, "walk": cmd_walk, "animate": cmd_animate, "course": cmd_course}


# --------------------------------------------------------------------------- studies (docs/studies.md)

def _add_study_parsers(sub) -> None:
    s = sub.add_parser("sweep", help="run a study: seeds x grid x backends, on all cores or a Dask cluster",
                       description="Run every cell of seeds x grid x backends as an ordinary run directory "
                                   "under OUT/runs/, skipping cells already finished; write OUT/results.csv "
                                   "(a row per run) and OUT/cycles.csv (a row per cycle). See docs/studies.md.")
    s.add_argument("target", metavar="SCENARIO|STUDY", help="a scenario file, or a study file (studies/NAME.toml)")
    s.add_argument("--seeds", metavar="SPEC", help="seeds like 1-20 or 1,4,9 (default: the scenario's or the study's)")
    s.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="sweep a scenario key over values, each read as --set reads it (repeatable; the product is swept)")
    s.add_argument("--backend", metavar="B1,B2", help="backends (for a study file: run only these)")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value in every cell (repeatable)")
    s.add_argument("--part", metavar="P1,P2", help="run only these parts of a study file")
    s.add_argument("--name", help="the study's name (default: the scenario's or the study file's)")
    s.add_argument("--out", required=True, help="the study directory (on a cluster: a shared file system)")
    s.add_argument("--jobs", type=int, help="worker processes (default: every core; with --scheduler local: workers; "
                                            "never more than the runs)")
    s.add_argument("--max-runs", type=int, metavar="N", default=None,
                   help="refuse a study of more than N runs (default 100000), counted before any work")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster: a scheduler address (tcp://host:8786), a scheduler file (.json) "
                        "or 'local' (needs the [cluster] extra; a local cluster is TLS-secured on loopback)")
    s.add_argument("--tls-ca-file", metavar="FILE",
                   help="with a tls:// --scheduler: the PEM file of the CA that signed the cluster's certificates "
                        "(default: Dask's configuration, distributed.comm.tls.*)")
    s.add_argument("--tls-cert", metavar="FILE", help="with a tls:// --scheduler: this client's PEM certificate")
    s.add_argument("--tls-key", metavar="FILE",
                   help="with a tls:// --scheduler: this client's PEM private key (unless --tls-cert holds it)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--dry-run", action="store_true", help="validate every cell and list them; run nothing")
    s.add_argument("--tables-only", action="store_true",
                   help="rewrite study.json and the tables from the run directories already there; run nothing")
    s.add_argument("--merge", action="append", default=[], metavar="SRC",
                   help="first copy in the finished runs of this study from the study directory SRC "
                        "(another --part, machine or backend; repeatable; SRC is only read)")

    r = sub.add_parser("report", help="write a study's report.md and figures from its tables",
                       description="Summarise STUDYDIR/results.csv and STUDYDIR/cycles.csv: converged fractions, "
                                   "winners, success rates with Wilson 95 % intervals, cycles to convergence.")
    r.add_argument("studydir", help="a directory written by mmb-lite sweep")
    r.add_argument("--out", help="the report file (default STUDYDIR/report.md; figures beside it)")
    r.add_argument("--suitable", "--claims", dest="suitable", metavar="K1,K2",
                   help="check a claim: the fraction of seeds converging into these instantiations")


def cmd_sweep(args) -> int:
    from .study import load_study, parse_grid, parse_seeds, study_from_scenario, sweep
    from .study.spec import is_study_file

    tls = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(tls) and not args.scheduler:
        flag = next(f for f, v in zip(("--tls-ca-file", "--tls-cert", "--tls-key"), tls) if v)
        raise ScenarioError(flag, "", "TLS credentials are for a running Dask scheduler: "
                            "give --scheduler tls://HOST:PORT")
    from .study.sweep import MAX_RUNS, check_runs

    if args.jobs is not None and args.jobs < 1:
        raise ScenarioError("--jobs", "", f"expected a positive number of processes, got {args.jobs}")
    max_runs = MAX_RUNS if args.max_runs is None else args.max_runs
    if max_runs < 1:
        raise ScenarioError("--max-runs", "", f"expected a positive number of runs, got {max_runs}")
    seeds = parse_seeds(args.seeds) if args.seeds is not None else None
    grid = [parse_grid(g) for g in args.grid]
    backends = [b.strip() for b in args.backend.split(",") if b.strip()] if args.backend else None
    if args.backend is not None and not backends:
        raise ScenarioError("--backend", "", f"expected backend names like planar,dart, got {args.backend!r}")
    if backends and len(set(backends)) != len(backends):
        twice = next(b for i, b in enumerate(backends) if b in backends[:i])
        raise ScenarioError("--backend", "", f"{twice!r} is listed twice: its cells would be one run each")
    if is_study_file(args.target):
        study = load_study(args.target)
        parts = [p.strip() for p in args.part.split(",")] if args.part else None
        study = study.with_options(seeds, backends, grid, args.overrides, parts)
        if args.name is not None:
            from dataclasses import replace

            from .grammar import check_name

            study = replace(study, name=check_name(args.name, "--name"))
    else:
        if args.part:
            raise ScenarioError("--part", "", "parts belong to study files; this is a scenario file")
        study = study_from_scenario(args.target, seeds, grid, backends, args.overrides, args.name)
    if args.dry_run:
        from pathlib import Path

        from .study.sweep import merge_preview, merge_sources

        check_runs(study, max_runs)             # counted before a cell is made
        cells = study.cells()
        out = Path(args.out).resolve()
        merged = {}
        for src in merge_sources(args.merge, study.name, out):
            for c in merge_preview(src, out / "runs", cells):
                merged.setdefault(c.id, src)
        for c in cells:
            print(f"{c.id}: {c.command()}" + (f"  (would be merged from {merged[c.id]})" if c.id in merged else ""))
        print(f"{len(cells)} runs of the study {study.name}"
              + (f", {len(merged)} of them to be merged" if args.merge else "") + "; nothing run")
        return 0
    done = sweep(study, args.out, jobs=args.jobs, scheduler=args.scheduler, quiet=args.quiet,
                 argv=_sweep_command(args), run=not args.tables_only, merge=args.merge, max_runs=max_runs,
                 tls=tls if any(tls) else None)
    for src, n in done.merged.items():
        print(f"merged {n} finished run{'s' if n != 1 else ''} from {src}")
    merged = sum(done.merged.values())
    if args.tables_only:
        print(f"{done.skipped + merged} of {done.cells} runs finished in {done.out}; nothing run")
        print(f"tables: {done.results} {done.cycles}")
        return 0
    finished = done.cells - len(done.failed)
    print(f"{done.cells} runs on {done.engine}: {finished} finished ({done.skipped} already were"
          + (f", {merged} merged" if merged else "") + "), "
          f"{len(done.failed)} failed; {done.wall_s:.1f} s")
    for cid in done.failed[:10]:
        print(f"  failed: {cid} (see {done.out / 'runs' / cid})", file=sys.stderr)
    print(f"tables: {done.results} {done.cycles}")
    return 1 if done.failed else 0


def _sweep_command(args) -> list[str]:
    """The sweep as a command line (recorded in study.json and quoted by the report)."""
    import shlex

    cmd = ["mmb-lite", "sweep", args.target]
    for flag, value in (("--seeds", args.seeds), ("--backend", args.backend), ("--part", args.part),
                        ("--name", args.name)):
        if value is not None:
            cmd += [flag, value]
    cmd += [a for g in args.grid for a in ("--grid", g)] + [a for o in args.overrides for a in ("--set", o)]
    cmd += ["--out", args.out]
    if args.jobs is not None:
        cmd += ["--jobs", str(args.jobs)]
    if getattr(args, "max_runs", None) is not None:
        cmd += ["--max-runs", str(args.max_runs)]
    if args.scheduler is not None:
        cmd += ["--scheduler", args.scheduler]
    for flag, value in (("--tls-ca-file", args.tls_ca_file), ("--tls-cert", args.tls_cert),
                        ("--tls-key", args.tls_key)):
        if value is not None:
            cmd += [flag, value]
    cmd += [a for src in args.merge for a in ("--merge", src)]
    if args.tables_only:
        cmd.append("--tables-only")
    return [shlex.quote(c) for c in cmd]


def cmd_report(args) -> int:
    from .study.report import write_report
    from .study.spec import parse_seeds

    suitable = None
    if args.suitable is not None:
        try:
            suitable = parse_seeds(args.suitable, "--suitable")
        except ScenarioError:
            suitable = (0,)
        from .scenario import MAX_INSTANTIATIONS

        if 0 in suitable or suitable[-1] > MAX_INSTANTIATIONS:       # Seeds: counted, not expanded
            raise ScenarioError("--suitable", "", f"expected instantiation numbers like 2,5,6 "
                                f"(1 <= k <= {MAX_INSTANTIATIONS}), got {args.suitable[:80]!r}")
    path, claims = write_report(args.studydir, out=args.out, suitable=suitable)
    for line in claims:
        print(line)
    print(f"wrote {path}")
    return 0


_COMMANDS.update(sweep=cmd_sweep, report=cmd_report)
