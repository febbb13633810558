"""Lesson 9 — what the 2-D abstraction keeps and what it loses.

The idea. Give the planar and the 3-D robot the same scenario, the same CPG state and
the same sequence of heading set-points. Each closes its own loop on its own measured
heading. Where their paths part is where the physics differ: stride length, slip,
turning rate, body sway.

What to look at. ``compare.png``: both paths (dots = decisions) and their divergence and
heading difference over time; ``compare.json``: the numbers.

Question. How fast does the divergence grow, and do the paths keep the same *shape*? For
the learning problem of the paper — is the planar robot a good enough model of the 3-D one?
Which number in compare.json would you check before trusting a planar result?

Run: python tutorials/09_backend_comparison.py --out DIR   (needs pip install "mmb-lite[dart]")
"""

# %%
import argparse
import sys
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from mmb_lite import load  # noqa: E402
from mmb_lite.compare import compare_backends, summary  # noqa: E402
from mmb_lite.viz import figures  # noqa: E402
from mmb_lite.course import save_figure, scenario_path, show_file  # noqa: E402

SCENARIO = scenario_path("paper_exp1.toml", globals().get("__file__"))   # beside the lesson or the notebook


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 9: backend comparison")
    ap.add_argument("--out", default="mmb-lite-lessons/09_backend_comparison")
    ap.add_argument("--fast", action="store_true", help="10 s of simulated time instead of 40")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = compare_backends(load(SCENARIO), ("planar", "dart"), seconds=10.0 if args.fast else 40.0)
    s = summary(result)
    (out / "compare.json").write_text(json.dumps(s, indent=2) + "\n")
    print(json.dumps(s, indent=2))
    print(f"wrote {show_file(figures.comparison(result, out / 'compare.png'))}")
    return {"out": out}


# %%
if __name__ == "__main__":
    main(None if "ipykernel" not in sys.modules else [])
