"""Lesson 8 — the same scenario on the 3-D robot.

The idea. Nothing in the scenario file names a physics engine except its default.
``--backend dart`` builds the hexapod as a 3-D multibody in DART: a box torso on a free
joint, coxa-femur-tibia legs with sphere feet, gravity, Coulomb friction, joint limits,
SERVO joint motors. The CPG, the locomotion mapping, the Motor Map, the reward set, the
automaton and the critic are the very same objects as on the planar backend.

What to look at. ``walk-dart.png`` and ``walk-dart.gif``: the stick-figure robot and its
footfall pattern — here the feet's *measured* contacts (a foot within 4 mm of the ground),
which follow the commanded stance at more than 90 % of the steps of the walk but not all
(the lesson prints both, its test checks the share; compare the first steps from rest).

``run/``: one learning cycle on the 3-D robot, its draw fixed to a suitable reward, k = 2:
R = -(1/I1)^2 (left to the automaton, the one cycle may draw any of the 8, most of which
cannot lead to the target — lesson 05's success rates). The Motor Map is trained from
scratch for a few epochs (``--help`` says how many), then evaluated: ``trajectories.png``
is the evaluation path, ``motor_map.png`` the trained map. The lesson prints how close
the trained robot came to the target, the critic's verdict and how eq. (2) or (3) moved
p_2 from 1/8 (its slow test checks that the default run reaches the target and raises
p_2). A full run, the automaton choosing, is ``mmb-lite run scenarios/paper_exp1.toml
--backend dart``.

Question. The 3-D robot and the planar one do not stride or turn at the same rate
(lesson 09 walks both side by side). Which modelling choices of the planar backend could
explain the differences?

Run: python tutorials/08_dart_backend.py --out DIR   (needs pip install "mmb-lite[dart]")
"""

# %%
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from mmb_lite import Experiment, load, read_run  # noqa: E402
from mmb_lite.robot import LEGS  # noqa: E402
from mmb_lite.viz import animate, figures, walk  # noqa: E402
from mmb_lite.course import in_background, lesson_main, scenario_path, show_file  # noqa: E402

SCENARIO = scenario_path("paper_exp1.toml", globals().get("__file__"))   # beside the lesson or the notebook
EPOCHS, FAST_EPOCHS = 5, 3       # training epochs of the one learning cycle (the paper: 100)
WALK_S, FAST_WALK_S = 2.0, 1.5   # seconds of the recorded walk
K = 2                            # the cycle's instantiation: (0,0,1,0), R = -(1/I1)^2


# %%
def learning_cycle(out, epochs):
    """One learning cycle on the 3-D robot, its draw fixed to k = K, into run directory
    ``out``; what the lesson prints of it."""
    sc = load(SCENARIO, overrides=[f"protocol.epochs={epochs}", "protocol.max_cycles=1"])
    exp = Experiment(sc, backend="dart", seed=1, force_k=K)    # k = 2 tried; the update is the automaton's own
    p0 = exp.learner.p[K - 1]
    summary = exp.run(out=str(out), quiet=True)
    return {"summary": summary, "cycle": exp.results[-1], "formula": exp.rewards.formula(K),
            "p_before": float(p0), "p_after": float(exp.learner.p[K - 1])}


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 8: the 3-D backend")
    ap.add_argument("--out", default="mmb-lite-lessons/08_dart_backend")
    ap.add_argument("--fast", action="store_true", help=f"a {FAST_WALK_S:g} s walk and a {FAST_EPOCHS}-epoch "
                                                        f"cycle instead of {WALK_S:g} s and {EPOCHS} epochs")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    epochs = FAST_EPOCHS if args.fast else EPOCHS
    # the learning cycle does not depend on the walk: it runs in a second process meanwhile
    cycle = in_background(learning_cycle, out / "run", epochs)

    sc = load(SCENARIO)
    rec = walk.record_walk(sc, "dart", seconds=FAST_WALK_S if args.fast else WALK_S, steer=0.1, every=2)
    walk_png = in_background(walk.walk_figure, rec, out / "walk-dart.png")      # drawn meanwhile
    measured = 100 * walk.contact_fractions(rec["stance"])
    commanded = 100 * walk.contact_fractions(rec["commanded"])
    agree = 100 * (rec["stance"] == rec["commanded"]).mean()
    print("on the ground (% of the walk), measured / commanded: "
          + ", ".join(f"{leg} {m:.0f}/{c:.0f}" for leg, m, c in zip(LEGS, measured, commanded))
          + f"; contact = command at {agree:.0f} % of the steps")
    print(f"wrote {animate.walk_gif(rec, out / 'walk-dart.gif')}")
    print(f"wrote {show_file(walk_png())}")

    try:
        done = cycle()
    except RuntimeError as exc:                      # e.g. --out DIR/run holds files of something else
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    run = read_run(out / "run")              # its paths and map (a Fig. 2 of one cycle is the line printed below)
    motor_map = in_background(figures.motor_map, sc, run.arrays, out / "run" / "motor_map.png")   # meanwhile
    print(f"wrote {show_file(figures.trajectories(sc, run.arrays, out / 'run' / 'trajectories.png'))}")
    print(f"wrote {show_file(motor_map())}")
    res, summary = done["cycle"], done["summary"]
    print(f"one cycle on dart, k = {res.k}, R = {done['formula']}, Motor Map trained {epochs} epochs: "
          f"closest approach to the target {res.min_distance_m:.3f} m (success within {sc.protocol.d_threshold_m:g} m): "
          f"{'success' if res.success else 'failure'}; p_{K} {done['p_before']:.4f} -> {done['p_after']:.4f} "
          f"(sim {summary['sim_time_s']:.0f} s in {summary['wall_time_s']:.1f} s wall)")
    return {"out": out, "stance": rec["stance"], "commanded": rec["commanded"], "cycle": res, "agree": agree,
            "p_before": done["p_before"], "p_after": done["p_after"], "threshold_m": sc.protocol.d_threshold_m}


# %%
if __name__ == "__main__":
    lesson_main(main)
