"""``mmb-lite run``: a scenario's experiment into its run directory, or ``--resume`` of an
interrupted run; SIGTERM ends a run as Ctrl-C does (``interrupted``, resumable)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import ScenarioError, _oneline
from .arguments import load_scenario


def add_parsers(sub) -> None:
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


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so a run records ``interrupted`` on its way out."""

    signum = 15


def _on_sigterm(signum, frame):
    raise Terminated()


def _resolved_text(args) -> str:
    """The scenario text a run with these arguments would save (for --resume checks)."""
    from ..experiment import resolve

    sc = load_scenario(args)
    return resolve(sc, args.backend, args.seed).to_toml()


def cmd_run(args) -> int:
    import signal

    from ..experiment import Experiment, resume
    from ..runlog import RunDirError, RunWriter, read_run
    from ..scenario import check_seed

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
        rec = read_run(out)             # every file checked before anything is said or done
        if rec.status == "finished":
            print(f"{out}: the run has finished ({len(rec.cycles)} cycles); nothing to resume")
            return 0
        if rec.live:
            raise RunDirError(f"--resume {out}", "the run is live (its process still holds the lock)")
        if args.scenario or args.overrides or args.seed is not None or args.backend:
            if _resolved_text(args) != rec.scenario_body:
                raise ScenarioError(f"--resume {out}", "", "this scenario (with the given --seed/--backend/--set) "
                                    "is not the one the run was started with; resume without them")
        print(f"resuming {_oneline(out)} after cycle {len(rec.cycles)} ({rec.status})", file=sys.stderr)
        units = rec.scenario().reward.units
        run = lambda: resume(out, quiet=args.quiet)         # noqa: E731
    else:
        if not args.scenario:
            raise ScenarioError("run", "", "expected a scenario file (or --resume RUNDIR)")
        sc = load_scenario(args)
        backend = args.backend or sc.meta.backend
        seed = sc.meta.seed if args.seed is None else args.seed
        out = Path(args.out) if args.out is not None else Path("runs") / f"{sc.name}-{backend}-{seed}"
        from ..runlog import check_replaceable

        check_replaceable(out, "--out" if args.out is not None else "run directory")   # before any work
        exp = Experiment(sc, backend=backend, seed=seed)
        units = sc.reward.units
        writer = RunWriter.create(out, exp.resolved_scenario().to_toml(),
                                  flag="--out" if args.out is not None else "run directory")
        if writer.took_over:
            print(_oneline(f"note: {out} was left by process {writer.took_over.get('pid')} on "     # read from .lock
                           f"{writer.took_over.get('host')}, which is gone; its run is replaced"), file=sys.stderr)
        run = lambda: exp.run(writer=writer, quiet=args.quiet)   # noqa: E731
    if args.plots:                                   # a user's figure there: refused before the run, not after
        from ..files import check_outputs
        from ..runlog import DRAWN

        check_outputs(out, {n: w for n, w in DRAWN.items() if w == "a figure"})
    old = signal.signal(signal.SIGTERM, _on_sigterm) if _main_thread() else None
    try:
        summary = run()
    except KeyboardInterrupt as exc:
        setattr(exc, "rundir", out)            # main() names the run directory in its message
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
        from ..viz import figures

        for path in figures.draw_run(out):
            print(f"wrote {path}")
    print(f"run directory: {out}")
    return 0


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _formula(summary: dict, units) -> str:
    from ..learning.reward import RewardSet

    rs = RewardSet(units, summary["instantiations"])
    return rs.formula(summary["winner"])


COMMANDS = {"run": cmd_run}
