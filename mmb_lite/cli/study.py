"""The sub-commands of studies: ``sweep`` (the cells of seeds x grid x backends, each an
ordinary run directory, and the tables made from them) and ``report`` (a study's
report.md and figures from its tables). See docs/studies.md."""

from __future__ import annotations

import sys
from typing import Sequence

from ..errors import ScenarioError


def add_parsers(sub) -> None:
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
    r.add_argument("--suitable", metavar="K1,K2",
                   help="check a claim: the fraction of seeds converging into these instantiations")


def cmd_sweep(args) -> int:
    from ..study import load_study, parse_grid, parse_seeds, study_from_scenario, sweep
    from ..study.study_file import is_study_file

    tls = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(tls) and not args.scheduler:
        flag = next(f for f, v in zip(("--tls-ca-file", "--tls-cert", "--tls-key"), tls) if v)
        raise ScenarioError(flag, "", "TLS credentials are for a running Dask scheduler: "
                            "give --scheduler tls://HOST:PORT")
    from ..study.sweep import MAX_RUNS, check_runs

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

            from ..grammar import check_name

            study = replace(study, name=check_name(args.name, "--name"))
    else:
        if args.part:
            raise ScenarioError("--part", "", "parts belong to study files; this is a scenario file")
        study = study_from_scenario(args.target, seeds, grid, backends, args.overrides, args.name)
    if args.dry_run:
        from pathlib import Path

        from ..study.merging import merge_preview, merge_sources

        check_runs(study, max_runs)             # counted before a cell is made
        cells = study.cells()
        out = Path(args.out).resolve()
        from_dir: dict[str, Path] = {}          # cell id -> the --merge directory it would come from
        for src_dir in merge_sources(args.merge, study.name, out):
            for c in merge_preview(src_dir, out / "runs", cells):
                from_dir.setdefault(c.id, src_dir)
        for c in cells:
            print(f"{c.id}: {c.command()}" + (f"  (would be merged from {from_dir[c.id]})" if c.id in from_dir else ""))
        print(f"{len(cells)} runs of the study {study.name}"
              + (f", {len(from_dir)} of them to be merged" if args.merge else "") + "; nothing run")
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
    from ..study.report import write_report
    from ..study.seeds import parse_seeds

    suitable: Sequence[int] | None = None
    if args.suitable is not None:
        try:
            suitable = parse_seeds(args.suitable, "--suitable")
        except ScenarioError:
            suitable = (0,)
        from ..scenario import MAX_INSTANTIATIONS

        if 0 in suitable or suitable[-1] > MAX_INSTANTIATIONS:       # Seeds: counted, not expanded
            raise ScenarioError("--suitable", "", f"expected instantiation numbers like 2,5,6 "
                                f"(1 <= k <= {MAX_INSTANTIATIONS}), got {args.suitable[:80]!r}")
    path, claims = write_report(args.studydir, out=args.out, suitable=suitable)
    for line in claims:
        print(line)
    print(f"wrote {path}")
    return 0


COMMANDS = {"sweep": cmd_sweep, "report": cmd_report}
