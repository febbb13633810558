"""The sub-command ``evaluate``: a behaviour from a grid of starts around the target
(:mod:`mmb_lite.evaluation`, docs/evaluate.md)."""

from __future__ import annotations

from ..errors import ScenarioError


def add_parsers(sub) -> None:
    e = sub.add_parser("evaluate", help="evaluate a behaviour from a grid of starts around the target",
                       description="Drive a behaviour as the protocol's evaluation does (greedy, no learning) from "
                                   "every start of distances x bearings x initial headings around the target; print "
                                   "a table, write OUT/evaluation.csv (a row per start), evaluation.json and "
                                   "evaluation.png (success and time to the target per start). See docs/evaluate.md.")
    e.add_argument("source", metavar="RUNDIR|SCENARIO",
                   help="a run directory (its Motor Map as trained in --cycle) or a scenario file (its behaviour, "
                        "or --behavior's)")
    e.add_argument("--cycle", type=int, help="with a run directory: the cycle whose trained map is evaluated "
                                             "(default: the last)")
    e.add_argument("--behavior", metavar="PLUGIN",
                   help="with a scenario file: evaluate this behaviour plugin instead of the scenario's (its "
                        "[behavior] table replaced, the inputs kept; set its keys with --set behavior.KEY=VALUE)")
    e.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value (repeatable)")
    e.add_argument("--distances", default="1.5,2.5,3.5", metavar="D1,D2,...",
                   help="distances of the starts from the target (m; default 1.5,2.5,3.5)")
    e.add_argument("--bearings", default="8", metavar="N|A1,A2,...",
                   help="bearings of the starts seen from the target (deg, world frame, 0 = +x): N evenly spaced from "
                        "0 (default 8), or angles with commas (one angle: 180,)")
    e.add_argument("--headings", default="4", metavar="N|O1,O2,...",
                   help="initial headings off facing the target (deg; 0 faces it, 180 faces away): N evenly spaced "
                        "from 0 (default 4), or angles with commas")
    e.add_argument("--backend", help="physics backend (default: the scenario's; a run's: the one it ran on)")
    e.add_argument("--seed", type=int, default=0, help="seed of every start's streams (default 0)")
    e.add_argument("--out", required=True, help="the folder of evaluation.csv, evaluation.json, evaluation.png")
    e.add_argument("--jobs", type=int, default=1, help="worker processes (default 1; with --scheduler local: workers)")
    e.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster: a scheduler address, a scheduler file (.json) or 'local' "
                        "(as mmb-lite sweep --scheduler)")
    e.add_argument("--tls-ca-file", metavar="FILE", help="with a tls:// --scheduler: the cluster's CA (PEM)")
    e.add_argument("--tls-cert", metavar="FILE", help="with a tls:// --scheduler: this client's certificate (PEM)")
    e.add_argument("--tls-key", metavar="FILE", help="with a tls:// --scheduler: this client's private key (PEM)")
    e.add_argument("--quiet", action="store_true", help="no progress bar")


def numbers(text: str, flag: str, count_allowed: bool) -> tuple[float, ...]:
    """The values of ``--distances``/``--bearings``/``--headings``: numbers with commas, or
    (``count_allowed``) one integer N for N angles evenly spaced from 0."""
    from ..evaluation import MAX_VALUES, even_angles

    text = text.strip()
    if count_allowed and text.isdigit():
        n = int(text)
        if not 1 <= n <= MAX_VALUES:
            raise ScenarioError(flag, "", f"expected a count of 1..{MAX_VALUES} angles, got {n}")
        return even_angles(n)
    parts = [p.strip() for p in text.split(",")]
    if parts and parts[-1] == "" and len(parts) > 1:
        parts = parts[:-1]          # "180," is the one angle 180
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        what = "an integer count or numbers with commas" if count_allowed else "numbers with commas"
        raise ScenarioError(flag, "", f"expected {what}, got {text!r}") from None
    return values


def cmd_evaluate(args) -> int:
    from pathlib import Path

    from ..evaluation import Grid, evaluate
    from .arguments import nonempty

    tls = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(tls) and not args.scheduler:
        flag = next(f for f, v in zip(("--tls-ca-file", "--tls-cert", "--tls-key"), tls) if v)
        raise ScenarioError(flag, "", "TLS credentials are for a running Dask scheduler: give --scheduler tls://HOST:PORT")
    grid = Grid(numbers(args.distances, "--distances", False), numbers(args.bearings, "--bearings", True),
                numbers(args.headings, "--headings", True))
    source = nonempty(args.source, "RUNDIR|SCENARIO", "a run directory or a scenario file")
    out = nonempty(args.out, "--out", "a folder")
    if args.backend is not None:
        nonempty(args.backend, "--backend", "a backend name")
    ev = evaluate(source, cycle=args.cycle, behavior=args.behavior, overrides=args.overrides, grid=grid,
                  backend=args.backend, seed=args.seed, jobs=args.jobs, scheduler=args.scheduler,
                  tls=tls if any(tls) else None, out=out, progress=not args.quiet)
    print(ev.table())
    print("wrote " + " ".join(str(Path(out) / n) for n in ("evaluation.csv", "evaluation.json", "evaluation.png")))
    return 0


COMMANDS = {"evaluate": cmd_evaluate}
