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


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mmb-lite",
        description="Motor Map Behaviors with an adaptive reward function on a CNN-CPG hexapod.",
        epilog="Start with: mmb-lite run scenarios/paper_exp1.toml --plots",
    )
    p.add_argument("--version", action="version", version=f"mmb-lite {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser("run", help="run a scenario's experiment and write its run directory")
    r.add_argument("scenario", help="scenario TOML file")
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
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception:
        traceback.print_exc()
        return 1


def _load(args):
    from .scenario import load

    sc = load(args.scenario, overrides=args.overrides)
    if getattr(args, "backend", None):
        from .plugins import registry

        registry().load("backends", args.backend, "--backend", "")
        sc.backend_params(args.backend)
    return sc


def cmd_run(args) -> int:
    sc = _load(args)
    backend = args.backend or sc.meta.backend
    seed = sc.meta.seed if args.seed is None else args.seed
    if seed < 0:
        raise ScenarioError("--seed", "", f"expected a non-negative integer, got {seed}")
    out = Path(args.out) if args.out else Path("runs") / f"{sc.name}-{backend}-{seed}"
    if out.exists() and not out.is_dir():
        raise ScenarioError("--out", "", f"{out} exists and is not a directory")
    from .experiment import Experiment

    exp = Experiment(sc, backend=backend, seed=seed)
    summary = exp.run(out=str(out), quiet=args.quiet)
    if summary["converged"]:
        w = summary["winner"]
        print(f"converged after {summary['cycles']} cycles: k = {w} {tuple(summary['winner_alpha'])} "
              f"({exp.rewards.formula(w - 1)})")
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


def cmd_validate(args) -> int:
    sc = _load(args)
    sys.stdout.write(sc.to_toml())
    print(f"# {args.scenario}: valid", file=sys.stderr)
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
    from .viz import figures

    rundir = Path(args.rundir)
    if not (rundir / "summary.json").is_file():
        raise ScenarioError(str(rundir), "", "not a run directory (no summary.json)")
    for path in figures.draw_run(rundir):
        print(f"wrote {path}")
    return 0


def _positive(value: float, flag: str) -> None:
    if not value > 0 or value != value:
        raise ScenarioError(flag, "", f"expected a positive number of seconds, got {value}")


def cmd_compare(args) -> int:
    import json

    from .compare import compare_backends, summary
    from .plugins import registry
    from .runlog import atomic_write
    from .viz import figures

    sc = _load(args)
    _positive(args.seconds, "--seconds")
    for name in args.backends:
        registry().load("backends", name, "--backends", "")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = compare_backends(sc, tuple(args.backends), args.seconds, args.seed)
    s = summary(result)
    atomic_write(out / "compare.json", (json.dumps(s, indent=2) + "\n").encode())
    path = figures.comparison(result, out / "compare.png")
    print(json.dumps(s, indent=2))
    print(f"wrote {path}")
    return 0


def cmd_walk(args) -> int:
    from .viz import walk

    sc = _load(args)
    _positive(args.seconds, "--seconds")
    if not -1.0 <= args.steer <= 1.0:
        raise ScenarioError("--steer", "", f"expected a number in [-1, 1], got {args.steer}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    backend = args.backend or sc.meta.backend
    rec = walk.record_walk(sc, backend, args.seconds, args.steer)
    print(f"wrote {walk.walk_figure(rec, out / f'walk-{backend}.png')}")
    if args.gif:
        print(f"wrote {walk.walk_gif(rec, out / f'walk-{backend}.gif')}")
    return 0


_COMMANDS = {"run": cmd_run, "validate": cmd_validate, "plugins": cmd_plugins, "plot": cmd_plot,
             "compare": cmd_compare, "walk": cmd_walk}
