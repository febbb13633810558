"""The sub-commands that draw: ``plot`` (a run directory's figures), ``compare`` (two
backends on one command stream), ``walk`` (the robot walking) and ``animate`` (a run's
learning, cycle by cycle)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import ScenarioError, _oneline
from .arguments import load_scenario, nonempty, seconds


def add_parsers(sub) -> None:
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


def cmd_plot(args) -> int:
    from ..runlog import read_run
    from ..viz import figures

    rundir = Path(nonempty(args.rundir, "RUNDIR", "a run directory"))
    rec = read_run(rundir)                   # refuses a corrupt, truncated or mixed directory
    if rec.status != "finished" and rec.cycles:
        print(f"note: {_oneline(rundir)}: {rec.status} after cycle {len(rec.cycles)}; drawing what exists", file=sys.stderr)
    for path in figures.draw_run(rundir, record=rec):
        print(f"wrote {path}")
    return 0


def cmd_compare(args) -> int:
    import json

    from ..compare import compare_backends, summary
    from ..files import check_outputs, write_output
    from ..plugins import registry
    from ..viz import figures

    sc = load_scenario(args)
    seconds(args.seconds, "--seconds", 3600.0)
    if args.seed is not None:
        from ..scenario import check_seed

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
    from ..files import check_outputs
    from ..viz import walk

    sc = load_scenario(args)
    seconds(args.seconds, "--seconds", 600.0)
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
        from ..viz import animate

        print(f"wrote {animate.walk_gif(rec, out / f'walk-{backend}.gif')}")
    return 0


def cmd_animate(args) -> int:
    from ..files import check_outputs
    from ..viz import animate

    nonempty(args.rundir, "RUNDIR", "a run directory")
    if args.out is not None and args.out.strip():        # a user's file there: refused before any frame
        check_outputs(Path(args.out).parent, {Path(args.out).name: "an animation"})
    print(f"wrote {animate.write(args.rundir, args.out, args.fps)}")
    return 0


COMMANDS = {"plot": cmd_plot, "compare": cmd_compare, "walk": cmd_walk, "animate": cmd_animate}
