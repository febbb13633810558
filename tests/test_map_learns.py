"""studies/what_the_map_learns.py: its verdicts are three-valued and count a family of maps
fairly (the starts of one map are not independent draws), and it never replaces a document
it did not write."""

import importlib.util
import sys

import pytest

from helpers import ROOT

SCRIPT = ROOT / "studies" / "what_the_map_learns.py"


@pytest.fixture(scope="module")
def study():
    spec = importlib.util.spec_from_file_location("what_the_map_learns", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod               # its dataclasses look their module up
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop(spec.name, None)


def rows(successes: int, n: int, bearing: float = 0.0) -> tuple[dict, ...]:
    return tuple({"success": i < successes, "bearing_deg": bearing, "distance_m": 2.5, "heading_offset_deg": 0.0}
                 for i in range(n))


def maps(study, *counts, n=48):
    return [study.Evaluated(f"m{i}", "paper", "planar", rows(s, n), k=2, seed=i) for i, s in enumerate(counts)]


def test_a_bound_holds_fails_or_is_not_decided(study):
    everything = lambda r: True          # noqa: E731
    assert study.bound_verdict("t", maps(study, 48, 47, 48, 46, 48), everything)["state"] == "holds"
    assert study.bound_verdict("t", maps(study, 2, 0, 5, 1, 3), everything)["state"] == "does not hold"
    v = study.bound_verdict("t", maps(study, 40, 38, 39), everything)
    assert v["state"] == "not decided" and v["label"] == "not decided at n = 3 maps"
    assert study.bound_verdict("t", [], everything)["state"] == "not measured"


def test_many_starts_of_few_maps_do_not_decide_what_the_maps_do_not(study):
    """Pooled, three maps that always reach the target and three that never do are 432 of 864
    starts, a rate whose Wilson interval lies far below 0.8; over maps the mean's bootstrap
    interval holds 0.8, so the claim is not decided, not refuted. Two maps, however many starts
    each, give no interval over maps: not decided either."""
    evs = [study.Evaluated(f"m{i}", "paper", "planar", rows(s, 144), seed=i) for i, s in enumerate((144,) * 3 + (0,) * 3)]
    v = study.bound_verdict("t", evs, lambda r: True)
    assert "432/864 = 0.50 [0.47, 0.53]" in v["measured"] and v["state"] == "not decided"
    two = study.bound_verdict("t", evs[:2], lambda r: True)
    assert two["state"] == "not decided" and "fewer than 5 maps" in two["measured"]
    one = study.bound_verdict("t", evs[:1], lambda r: True)          # one map: its starts are what there is
    assert one["state"] == "holds"


def test_the_training_bearing_is_told_apart_from_the_others(study):
    assert study.at_training_bearing({"bearing_deg": 180.0}) and study.at_training_bearing({"bearing_deg": -180.0})
    assert not study.at_training_bearing({"bearing_deg": 135.0}) and study.other({"bearing_deg": 0.0})
    e = study.Evaluated("m", "paper", "planar", rows(6, 6, 180.0) + rows(1, 42, 45.0))
    assert study.count(e.rows, study.at_training_bearing) == (6, 6)
    assert study.count(e.rows, study.other) == (1, 42)


def test_two_families_are_compared_by_their_maps_and_holm_adjusted(study):
    out = study.comparisons([("far", [0.9, 0.8, 0.95, 0.85, 0.9, 1.0], [0.0, 0.05, 0.02, 0.0, 0.1, 0.05]),
                             ("same", [0.5, 0.4, 0.6], [0.5, 0.6, 0.4])])
    assert out[0]["state"] == "holds" and "(of 2)" in out[0]["measured"]
    assert out[1]["state"] == "not decided" and out[1]["label"].startswith("not detected at n = 3 vs 3")
    assert "smallest p-value is 0.1" in out[1]["measured"]             # 2 of the 20 splits of 3 vs 3 maps


def test_a_document_or_figure_it_did_not_write_stops_it_before_it_writes(study, tmp_path):
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "mine.md").write_text("# my notes\n")
    (docs / "page-headings.png").write_bytes(b"my picture")
    for doc, kept in ((docs / "mine.md", docs / "mine.md"), (docs / "page.md", docs / "page-headings.png")):
        with pytest.raises(SystemExit, match="was not written by this script"):
            study.write(tmp_path / "runs", doc, [21], [], [])
        assert kept.read_bytes() in (b"# my notes\n", b"my picture")
    assert not (docs / "page.md").exists()                    # refused before anything was written


@pytest.mark.slow
def test_with_nothing_measured_the_page_says_so_and_is_its_own(study, tmp_path):
    docs = tmp_path / "docs"
    study.write(tmp_path / "runs", docs / "page.md", [21], [], [])      # nothing measured: a page that says so
    text = (docs / "page.md").read_text()
    assert text.startswith(study.MARK) and "Not finished yet (not counted): paper 21, bearing 21" in text
    assert study._ours(docs / "page.md") and study._ours(docs / "page-headings.png")
    assert sorted(p.name for p in docs.iterdir()) == ["page-generalise.png", "page-headings.png", "page.md"]


# --------------------------------------------------------------------------- PPO against the Motor Map

def grid_rows(study, successes_at_training: int, successes_elsewhere: int) -> list[dict]:
    """The study's planar grid with the first starts of the training bearing and of the others reached."""
    out, seen = [], {True: 0, False: 0}
    for i, s in enumerate(study.grids()["planar"].starts((2.5, 0.0))):
        home = study.at_training_bearing(s)
        seen[home] += 1
        out.append({**s, "start": i, "success": seen[home] <= (successes_at_training if home else successes_elsewhere)})
    return out


def write_ppo(study, runs, reward: str, seed: int, rates: list[float], grid: list[dict], steps: int | None = None):
    """A PPO run directory as examples/ppo_pursuit.py writes it (the parts the study reads)."""
    import csv
    import io
    import json

    d = study.ppo_dir(runs, reward, seed)
    d.mkdir(parents=True)
    every = study.PPO_CHECK_EVERY * study.PPO_ENVS * study.PPO_N_STEPS
    curve = [{"steps": every * i, "sim_time_s": 2000.0 * i, "success_rate": r} for i, r in enumerate(rates)]
    (d / "ppo.json").write_text(json.dumps({
        "steps": study.PPO_STEPS if steps is None else steps, "checks": study.CHECKS, "seed": seed, "frame": "world",
        "envs": study.PPO_ENVS, "n_steps": study.PPO_N_STEPS,
        "observe_heading": False, "reward": "distance" if reward == "distance" else f"R{reward} = -(1/I1)^2",
        "curve": curve}))
    g = study.grids()["planar"]
    (d / "evaluation.json").write_text(json.dumps({
        "grid": {"distances_m": list(g.distances_m), "bearings_deg": list(g.bearings_deg),
                 "headings_deg": list(g.headings_deg)}, "seed": seed, "backend": "planar"}))
    from mmb_lite.evaluation import COLUMNS

    buf = io.StringIO()
    w = csv.DictWriter(buf, COLUMNS, extrasaction="ignore")
    w.writeheader()
    for r in grid:
        w.writerow({**{k: 0.0 for k in COLUMNS}, **r, "behavior": "ppo", "backend": "planar", "seed": seed,
                    "time_to_target_s": ""})
    (d / "evaluation.csv").write_text(buf.getvalue())


def write_checks(study, runs, t, rates: list[float], cycle_s: float = 900.0):
    import json

    rows = [{"cycle": i + 1, "k": 2, "max_p": 0.5, "sim_time_s": cycle_s * (i + 1), "success_rate": r}
            for i, r in enumerate(rates)]
    p = study.checks_path(runs, t)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"run": str(t.path), "checks": study.CHECKS, "cycles": len(rows), "rows": rows}))


def test_ppo_and_the_motor_map_are_timed_on_the_checks_and_a_learner_that_never_keeps_them_is_censored(study, tmp_path):
    """First: the first check at 9 of 10; kept: the first from which every later one is; never:
    censored at the end of training. A PPO run of other settings is not counted but named."""
    runs = tmp_path / "runs"
    write_ppo(study, runs, "2", 0, [0.2, 1.0, 0.8, 0.9, 1.0, 1.0, 1.0], grid_rows(study, 6, 2))   # falls back at 2048
    write_ppo(study, runs, "2", 1, [0.3, 0.9, 1.0, 1.0, 1.0, 1.0, 1.0], grid_rows(study, 5, 0))
    write_ppo(study, runs, "distance", 0, [0.9, 0.5, 0.9, 0.7, 0.9, 1.0, 0.6], grid_rows(study, 4, 1))  # never kept
    write_ppo(study, runs, "distance", 1, [0.1, 1.0], grid_rows(study, 6, 0), steps=2048)            # other settings
    t = study.Trained("paper", 21, tmp_path / "paper_exp1-planar-21", True, 2, 4, True, 4, 2)
    write_checks(study, runs, t, [0.0, 1.0, 0.5, 1.0])
    ev = study.Evaluated("paper 21", "paper", "planar", tuple(grid_rows(study, 6, 3)), 2, 21)
    ls = study.learners(runs, [0, 1], [t], [ev])
    got = {(x.name, x.seed): (x.first, x.kept, x.end, x.untrained) for x in ls}
    assert got == {(study.PPO_NAMES["2"], 0): (2000.0, 6000.0, 12000.0, 0.2),
                   (study.PPO_NAMES["2"], 1): (2000.0, 2000.0, 12000.0, 0.3),
                   (study.PPO_NAMES["distance"], 0): (0.0, None, 12000.0, 0.9),          # passed untrained
                   (study.MM_NAME, 21): (1800.0, 3600.0, 3600.0, None)}
    assert study._times([x for x in ls if x.name == study.PPO_NAMES["distance"]], "kept") == ([12000.0], [False])
    text = "\n".join(study.ppo_section(runs, [0, 1], [t], [ev]))
    assert f"Not measured yet (not counted): {study.PPO_NAMES['distance']} seed 1." in text
    assert "| 1 (0) |" in text and "1 of 1 censored at 12000" in text          # the distance's run never kept them
    assert "cycle 2 (k = 2), 1800 s" in text and "cycle 4 (k = 2), 3600 s" in text
    assert "13/96 = 0.14" in text                       # PPO R_2 from the grid: 6 + 2 and 5 + 0 of 48 starts
    assert "fell below them again after the first time in 1 of 2 (seed 0)" in text
    assert "did not keep them to the end of training: seed 0" in text
    assert f"Before any update, 1 of the 3 PPO runs already passed the checks ({study.PPO_NAMES['distance']} seed 0: " \
        "9 of 10)" in text
    assert "Holm over these 6" in text and "log-rank" in text
    assert "of the 1 cycles after a run's first pass whose map fell below the checks, 0 had drawn" in text


def test_what_is_measured_is_not_measured_again_and_what_is_missing_is_run(study, tmp_path, monkeypatch):
    runs = tmp_path / "runs"
    write_ppo(study, runs, "2", 0, [1.0, 1.0], grid_rows(study, 6, 0))
    write_ppo(study, runs, "2", 1, [1.0, 1.0], grid_rows(study, 6, 0), steps=2048)     # other settings: run again
    t = study.Trained("paper", 21, tmp_path / "paper_exp1-planar-21", True, 2, 4, True, 4, 2)
    ran = []

    class Done:
        returncode, stderr, stdout = 0, "", '[{"cycle": 1, "k": 2, "max_p": 0.5, "sim_time_s": 900.0, "success_rate": 1.0}]'

    monkeypatch.setattr(study.subprocess, "run", lambda cmd, **kw: ran.append(cmd) or Done())
    study.measure_ppo(runs, [0, 1], [t], 1)
    assert [c[1].rsplit("/", 1)[-1] for c in ran] == ["ppo_pursuit.py"] * 3 + ["motor_map_checks.py"]
    assert [(c[c.index("--reward") + 1], c[c.index("--seed") + 1]) for c in ran[:3]] == \
        [("2", "1"), ("distance", "0"), ("distance", "1")]
    assert str(study.ppo_dir(runs, "distance", 0)) == ran[1][ran[1].index("--out") + 1]
    assert study.checks_path(runs, t).exists()            # the checks' JSON kept: its run has 4 cycles, so ...
    ran.clear()
    study.measure_ppo(runs, [0], [t], 1)                  # ... it is judged again (1 row), PPO's distance run too
    assert len(ran) == 2
    write_checks(study, runs, t, [0.0, 1.0, 0.5, 1.0])
    write_ppo(study, runs, "distance", 0, [1.0, 1.0], grid_rows(study, 6, 0))
    ran.clear()
    study.measure_ppo(runs, [0], [t], 1)
    assert ran == []
