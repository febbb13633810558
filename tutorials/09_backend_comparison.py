"""Lesson 9 — what the 2-D abstraction keeps and what it loses.

The idea. Give the planar and the 3-D robot the same scenario, the same CPG state and
the same sequence of heading set-points. Each closes its own loop on its own measured
heading and walks until it has reached every set-point, so the two runs need not last
the same simulated time (the lesson prints both; the figure covers the shorter). Where
their paths part is where the physics differ: stride length, slip, turning rate, body
sway.

What to look at. ``compare.png``: both paths (dots = decisions) and their divergence and
heading difference over time; ``compare.json``: the numbers.

Question. How fast does the divergence grow, and do the paths keep the same *shape*? For
the learning problem of the paper — is the planar robot a good enough model of the 3-D one?
Which number in compare.json would you check before trusting a planar result?

Run: python tutorials/09_backend_comparison.py --out DIR   (needs pip install "mmb-lite[dart]")
"""

# %%
import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from mmb_lite import load  # noqa: E402
from mmb_lite.compare import command_stream, compare_runs, run_backend, summary  # noqa: E402
from mmb_lite.viz import figures  # noqa: E402
from mmb_lite.course import in_background, lesson_main, scenario_path, show_file  # noqa: E402

SCENARIO = scenario_path("paper_exp1.toml", globals().get("__file__"))   # beside the lesson or the notebook
SETPOINTS, FAST_SETPOINTS = 24, 6          # heading set-points (decisions) of the run and of --fast


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 9: backend comparison")
    ap.add_argument("--out", default="mmb-lite-lessons/09_backend_comparison")
    ap.add_argument("--fast", action="store_true", help=f"{FAST_SETPOINTS} heading set-points instead of "
                    f"{SETPOINTS} (each backend walks until it has reached them; the lesson prints how long that took)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sc = load(SCENARIO)
    setpoints = command_stream(sc.meta.seed, FAST_SETPOINTS if args.fast else SETPOINTS)
    # the two robots do not depend on each other: the planar one walks in a second process
    planar = in_background(run_backend, sc, "planar", setpoints, sc.meta.seed)
    dart = run_backend(sc, "dart", setpoints, sc.meta.seed)
    result = compare_runs([planar(), dart], setpoints)       # what compare_backends(sc, ...) returns
    s = summary(result)
    (out / "compare.json").write_text(json.dumps(s, indent=2) + "\n")
    print(json.dumps(s, indent=2))
    print(f"{len(setpoints)} heading set-points: " + ", ".join(
        f"{r['backend']} reached them in {d:.1f} s of simulated time" for r, d in zip(result["runs"], result["duration_s"]))
        + f"; the figure covers the first {result['t'][-1]:.1f} s")
    print(f"wrote {show_file(figures.comparison(result, out / 'compare.png'))}")
    return {"out": out, "setpoints": len(setpoints), "duration_s": result["duration_s"],
            "t_end_s": float(result["t"][-1]), "summary": s}


# %%
if __name__ == "__main__":
    lesson_main(main)
