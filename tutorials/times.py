"""Time every lesson and write the time column of tutorials/README.md.

    python tutorials/times.py [--write] [--lessons 01 03 ...]

Runs each lesson as its own process, as a student would (``python tutorials/NN_x.py
--out TMP``, with Python's bytecode cache on: the package is compiled once first, as a
student's first run does), and measures its wall time and CPU time (user + system of the
process and of the processes it starts).
It also times the GIF writing of the lessons that write one, on the lesson's own
output, as a share of the lesson's CPU time, and the bare pymunk step (the planar
engine alone, ``benchmarks/engine_overhead.py``) so that a reader can scale the times
to another machine. Prints JSON; ``--write`` rewrites the table of tutorials/README.md
between its ``times:`` markers, naming the machine and how much of its CPU other processes
took while the lessons ran (Linux; 0 % is a quiet machine).

Lessons 08 and 09 need the [dart] extra; without dartpy they are reported as skipped.
"""

from __future__ import annotations

import argparse
import importlib.util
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

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
README = HERE / "README.md"
BEGIN, END = "<!-- times:begin -->", "<!-- times:end -->"

CONCEPTS = {
    "01_cnn_cell": ("CNN cell, PWL output, limit cycle (and a parameter set without one)", "—"),
    "02_cpg_gaits": ("six coupled cells; tripod, ripple, wave; a live gait switch; CNN vs phase CPG", "01"),
    "03_planar_walking": ("locomotion mapping, steering, heading set-points on the planar robot (PNG + GIF)", "02"),
    "04_motor_map": ("the Motor Map learning rule on a kinematic pursuit task", "—"),
    "05_learning_automaton": ("reward instantiations, L_R-P (eqs. 2-3) vs L_R-I vs pursuit, a Fig. 2", "—"),
    "06_paper_experiment1": ("the paper's experiment 1 end to end (Fig. 2, paths, the learned map, learning.gif)", "03-05"),
    "07_experiment2_and_faults": ("experiment 2 (noisy detector) and recovery from a dead detector", "06"),
    "08_dart_backend": ("the same scenario on the 3-D dartpy robot", "06, `[dart]`"),
    "09_backend_comparison": ("what the 2-D abstraction keeps and loses", "08, `[dart]`"),
}


def machine() -> dict:
    """The machine's facts (those every timing in mmb-lite records)."""
    from mmb_lite.study.machine import machine as facts

    m = facts()
    return {"cpu": m["cpu"], "cores": m["cpus"], "python": m["python"], "system": platform.system()}


def bare_pymunk_step_us(repeats: int = 3) -> float:
    spec = importlib.util.spec_from_file_location("engine_overhead", ROOT / "benchmarks" / "engine_overhead.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    loop = mod.ClosedLoop("planar")             # the robot's joint commands over 5 s, replayed open-loop
    log, dt = loop.record(5.0), loop.cosim.backend.dt
    return statistics.median(mod.bare("planar", log, dt) for _ in range(repeats))


def student_env() -> dict:
    """The environment a lesson runs in: this one, headless, with Python's bytecode cache
    on as a student's Python has it (``PYTHONDONTWRITEBYTECODE`` removed)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["MPLBACKEND"] = "Agg"
    return env


def compile_package() -> None:
    """Compile mmb-lite's modules once (a student's first run does), so that every lesson
    is timed as the runs after it are."""
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "mmb_lite")], check=True,
                   env=student_env(), stdout=subprocess.DEVNULL)


def cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_lesson(path: Path, out: Path) -> dict:
    from mmb_lite.study.machine import busy_cpu_seconds

    c0, w0, b0 = cpu_children(), time.perf_counter(), busy_cpu_seconds()
    proc = subprocess.run([sys.executable, str(path), "--out", str(out)], capture_output=True, text=True,
                          cwd=out.parent, env=student_env())
    wall, cpu, b1 = time.perf_counter() - w0, cpu_children() - c0, busy_cpu_seconds()
    if proc.returncode != 0:
        raise SystemExit(f"error: {path.name} failed:\n{proc.stderr[-2000:]}")
    other = None if b0 is None or b1 is None else max(0.0, (b1 - b0) - cpu)
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "other_cpu_s": other, "stdout": proc.stdout}


def gif_cpu_s(name: str, out: Path, stdout: str) -> float | None:
    """CPU seconds the lesson spends writing its GIF (re-timed on the lesson's output)."""
    from mmb_lite import load
    from mmb_lite.viz import animate, walk

    if name == "03_planar_walking":
        m = re.search(r"GIF written in ([0-9.]+) s CPU", stdout)
        return float(m.group(1)) if m else None
    if name in ("06_paper_experiment1", "07_experiment2_and_faults"):
        rundir = out if name.startswith("06") else out / "fault"
        t = time.process_time()
        animate.write(rundir, Path(tempfile.mkdtemp()) / "learning.gif")
        return time.process_time() - t
    if name == "08_dart_backend":
        spec = importlib.util.spec_from_file_location("lesson08", HERE / f"{name}.py")
        lesson = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(lesson)
        rec = walk.record_walk(load(lesson.SCENARIO), "dart", seconds=lesson.WALK_S, steer=0.1, every=2)
        t = time.process_time()
        animate.walk_gif(rec, Path(tempfile.mkdtemp()) / "walk-dart.gif")
        return time.process_time() - t
    return None


def table(results: dict, info: dict) -> str:
    rows = ["| lesson | concept | wall | CPU | GIF share of CPU | needs |", "|---|---|---|---|---|---|"]
    for name, (concept, needs) in CONCEPTS.items():
        r = results.get(name)
        if r is None or r.get("skipped"):
            wall = cpu = gif = "—" if r is None else "skipped (no dartpy)"
        else:
            wall, cpu = f"{r['wall_s']:.1f} s", f"{r['cpu_s']:.1f} s"
            gif = f"{100 * r['gif_share']:.0f} %" if r.get("gif_share") is not None else ""
        rows.append(f"| `{name}.py` | {concept} | {wall} | {cpu} | {gif} | {needs} |")
    done = [r for r in results.values() if not r.get("skipped")]
    rows.append(f"| **all** | | **{sum(r['wall_s'] for r in done):.1f} s** | **{sum(r['cpu_s'] for r in done):.1f} s** | | |")
    m = info["machine"]
    note = (f"\nMeasured<!-- repo:begin --> by `python tutorials/times.py --write`<!-- repo:end --> on {info['date']}: "
            f"{m['cpu']}, {m['cores']} cores, Python {m['python']}; {info['quiet']}. "
            f"Bare pymunk step on this machine: {info['bare_pymunk_step_us']:.1f} µs<!-- repo:begin --> — to estimate "
            f"another machine, scale by the ratio of its bare step (`python benchmarks/engine_overhead.py`)"
            f"<!-- repo:end -->.")
    return "\n".join(rows) + "\n" + note


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="rewrite the time table of tutorials/README.md")
    ap.add_argument("--lessons", nargs="*", help="lesson numbers to run (default: all)")
    args = ap.parse_args(argv)
    try:
        import dartpy  # noqa: F401
        have_dart = True
    except ImportError:
        have_dart = False
    info = {"machine": machine(), "date": time.strftime("%Y-%m-%d")}
    info["bare_pymunk_step_us"] = round(bare_pymunk_step_us(), 2)
    results = {}
    compile_package()
    with tempfile.TemporaryDirectory(prefix="mmb-lite-times-") as tmp:
        for name in CONCEPTS:
            if args.lessons and name[:2] not in args.lessons:
                continue
            if name[:2] in ("08", "09") and not have_dart:
                results[name] = {"skipped": True}
                continue
            out = Path(tmp) / name
            r = run_lesson(HERE / f"{name}.py", out)
            gif = gif_cpu_s(name, out, r.pop("stdout"))
            if gif is not None:
                r["gif_cpu_s"] = round(gif, 2)
                r["gif_share"] = round(gif / r["cpu_s"], 3)
            results[name] = r
            print(f"{name}: {r}", file=sys.stderr, flush=True)
    done = [r for r in results.values() if not r.get("skipped")]
    info["total_wall_s"] = round(sum(r["wall_s"] for r in done), 2)
    others = [r.pop("other_cpu_s") for r in done]
    if done and None not in others:
        share = sum(others) / (info["total_wall_s"] * info["machine"]["cores"])
        info["other_processes_cpu_share"] = round(share, 3)
        info["quiet"] = (f"other processes took {100 * share:.1f} % of the machine's CPU while the lessons ran"
                         + (" (the machine was shared: the times are inflated)" if share > 0.05 else ""))
    else:
        info["quiet"] = "whether other processes ran is not known on this system"
    info["total_cpu_s"] = round(sum(r["cpu_s"] for r in done), 2)
    print(json.dumps({"info": info, "lessons": results}, indent=2))
    if args.write:
        text = README.read_text(encoding="utf-8")
        i, j = text.index(BEGIN) + len(BEGIN), text.index(END)
        README.write_text(text[:i] + "\n" + table(results, info) + "\n" + text[j:], encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
