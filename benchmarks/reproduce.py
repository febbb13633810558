"""The reproduction of the paper's experiments — a thin wrapper over the study commands.

The reproduction is the study ``studies/reproduction.toml`` (both experiments, 20 planar
seeds, 5 seeds on the 3-D robot, and the learning-switched-off control). This script runs::

    mmb-lite sweep studies/reproduction.toml --out runs/reproduction [--backend B] [--jobs N]
    mmb-lite report runs/reproduction --out docs/reproduction.md

Finished runs are skipped, so the planar and the 3-D parts can be run at different times
into the same study directory and one report.

Usage::

    python benchmarks/reproduce.py --backend planar      # the planar parts
    python benchmarks/reproduce.py --backend dart        # the 3-D parts (long)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    from mmb_lite import cli

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", help="run only this backend's parts (planar, dart)")
    ap.add_argument("--jobs", type=int)
    ap.add_argument("--seeds", help="replace every part's seeds (a reduced check; do not write docs/ with it)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--study-dir", default=str(ROOT / "runs" / "reproduction"))
    ap.add_argument("--out", default=str(ROOT / "docs" / "reproduction.md"))
    args = ap.parse_args()
    sweep = ["sweep", str(ROOT / "studies" / "reproduction.toml"), "--out", args.study_dir]
    if args.backend:
        sweep += ["--backend", args.backend]
    if args.jobs:
        sweep += ["--jobs", str(args.jobs)]
    if args.seeds:
        sweep += ["--seeds", args.seeds]
    sweep += [a for o in args.overrides for a in ("--set", o)]
    code = cli.main(sweep)
    if code == 2:
        return code
    return cli.main(["report", args.study_dir, "--out", args.out]) or code


if __name__ == "__main__":
    sys.exit(main())
