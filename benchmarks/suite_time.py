"""Wall and CPU time of the default test suite, as CI runs it, against the bare physics engine.

The suite is the README's test command, ``python -m pytest -q`` (pyproject's addopts: the
tests not marked slow, on every core with pytest-xdist), run in a fresh ``git clone`` of
HEAD: no byte-code or pytest cache and an empty folder for pytest's temporary files, as on
a CI machine. The clone's own ``mmb_lite`` and
tests are the ones imported (``PYTHONPATH``); the installed dependencies are this
environment's. Around each repeat the bare planar engine's cost per physics step is timed
(``benchmarks/engine_overhead.py``'s replay of recorded joint commands straight into
pymunk), so that a suite time can be read against the machine's speed at that moment:
``suite_per_bare_step`` is the suite's wall time in units of bare physics steps.

Prints JSON::

    {"suite": {"wall_s": .., "cpu_s": .., "passed": .., "skipped": .., ...},
     "bare_planar_step_us": .., "suite_per_bare_step": .., "machine": {...}}

Usage: python benchmarks/suite_time.py [--repeats 1] [--commit HEAD] [--workers auto]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from engine_overhead import ClosedLoop, bare  # noqa: E402


def bare_planar_step_us(repeats: int = 5, seconds: float = 5.0) -> float:
    """Median µs per step of the bare pymunk engine replaying a closed loop's commands."""
    loop = ClosedLoop("planar")
    log = loop.record(seconds)
    return statistics.median(bare("planar", log, loop.cosim.backend.dt) for _ in range(repeats))


def children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_suite(clone: Path, workers: str, temproot: Path) -> dict:
    """One run of the default suite in ``clone``: wall and CPU seconds, pytest's counts.

    pytest's temporary folders go under the empty ``temproot``, as on a fresh CI machine:
    under the system's, pytest would first delete the oldest of the suites run before
    (some thousands of files each), which a fresh machine does not do."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}   # CI writes byte code
    env["PYTHONPATH"] = str(clone)
    env["PYTEST_DEBUG_TEMPROOT"] = str(temproot)
    command = [sys.executable, "-m", "pytest", "-q", "-rfE", "-p", "no:cacheprovider"]
    if workers != "auto":
        command += ["-n", workers]
    cpu, t = children_cpu_s(), time.perf_counter()
    proc = subprocess.run(command, cwd=clone, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t, children_cpu_s() - cpu
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    counts = {word: int(n) for n, word in re.findall(r"(\d+) (passed|failed|skipped|errors?|deselected)", last)}
    return {"wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "exit_code": proc.returncode,
            "passed": counts.get("passed", 0), "failed": counts.get("failed", 0),
            "skipped": counts.get("skipped", 0), "pytest_says": last,
            "failures": [ln for ln in proc.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--commit", default="HEAD", help="the commit to clone (default HEAD)")
    ap.add_argument("--workers", default="auto", help="pytest-xdist workers (default: the addopts' -n auto)")
    args = ap.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", args.commit], cwd=ROOT, capture_output=True,
                            text=True, check=True).stdout.strip()
    runs, bares = [], [bare_planar_step_us()]
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="mmb-suite-") as tmp:
            clone = Path(tmp) / "clone"
            subprocess.run(["git", "clone", "--quiet", "--no-checkout", str(ROOT), str(clone)], check=True)
            subprocess.run(["git", "checkout", "--quiet", commit], cwd=clone, check=True)
            temproot = Path(tmp) / "tmp"
            temproot.mkdir()
            runs.append(run_suite(clone, args.workers, temproot))
        bares.append(bare_planar_step_us())
    wall = statistics.median(r["wall_s"] for r in runs)
    bare_us = statistics.median(bares)
    out = {"commit": commit,
           "suite": {"wall_s": wall, "cpu_s": statistics.median(r["cpu_s"] for r in runs), "repeats": runs},
           "bare_planar_step_us": round(bare_us, 2), "bare_planar_step_us_all": [round(b, 2) for b in bares],
           "suite_per_bare_step": round(wall / (bare_us * 1e-6)),
           "machine": {"python": platform.python_version(), "processor": platform.machine(),
                       "cpus": os.cpu_count(), "load_average_at_end": [round(v, 2) for v in os.getloadavg()]}}
    print(json.dumps(out, indent=2))
    return 0 if all(r["exit_code"] == 0 for r in runs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
