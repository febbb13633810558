"""The statistics behind a report's verdicts, each checked against hand-worked
values and, where installed, against scipy and lifelines (the ``[test]`` extra has both):

* three-valued verdicts of a claim with a bound, and the n that would decide it, recomputed;
* Kaplan-Meier median and its 95 % interval: a hand-worked example, then lifelines on random
  censored data; the log-rank test against lifelines' ``logrank_test``;
* Fisher's exact test by hand and against scipy; its exact power and the smallest
  detectable difference; Newcombe's interval against Newcombe's published example; Holm;
* a report written from a small synthetic study folder shows the verdicts and censored runs;
* the new claim fields (``reference``, ``equivalence_margin``, kind ``cycles``) are validated
  in a study file and in the study.json a report reads.
"""

import csv
import json
import math

import numpy as np
import pytest

from mmb_lite.errors import ScenarioError
from mmb_lite.study.stats import (claim_side, detectable_difference, fisher_exact, fisher_power, fisher_table, holm,
                                  newcombe, runs_to_decide, wilson)
from mmb_lite.study.survival import detectable_hazard_ratio, kaplan_meier, logrank
from mmb_lite.study.verdicts import FAILS, HOLDS, UNDECIDED, fraction_verdict

Z = 1.959963984540054


# --------------------------------------------------------------------------- verdicts of a bound

def test_twenty_of_twenty_against_0_9_is_not_decided_and_says_when_it_would_be():
    v = fraction_verdict({"at_least": 0.9}, 20, 20)
    assert v.state == UNDECIDED and v.label == "not decided at n = 20"
    assert v.measured == "20/20 = 1.00 [0.84, 1.00]"
    assert "from n = 35 runs" in v.note
    # recomputed: at the observed rate 1.0 the Wilson lower bound n / (n + z^2) reaches 0.9 at 35, not 34
    assert wilson(35, 35)[0] >= 0.9 > wilson(34, 34)[0]
    assert 34 < Z * Z * 0.9 * 0.1 / 0.1 ** 2 <= 35
    assert fraction_verdict({"at_least": 0.9}, 35, 35).state == HOLDS


def test_clear_cases_hold_or_do_not():
    assert fraction_verdict({"at_least": 0.5}, 10, 10).state == HOLDS            # [0.72, 1.00]
    assert fraction_verdict({"at_least": 0.9}, 2, 20).state == FAILS             # [0.03, 0.30]
    assert fraction_verdict({"at_most": 0.15}, 1, 131).state == HOLDS            # [0.00, 0.04]
    assert fraction_verdict({"at_most": 0.15}, 10, 20).state == FAILS            # [0.30, 0.70]
    assert fraction_verdict({"at_least": 0.9}, 0, 0) is None


def test_a_pooled_success_rate_counts_evaluations_then_runs():
    v = fraction_verdict({"at_most": 0.15}, 0, 15, runs=5)        # the 3-D exp. 1's unsuitable k: [0.00, 0.20]
    assert v.state == UNDECIDED
    need = runs_to_decide(0.0, 0.15, at_least=False)
    assert wilson(0, need)[1] <= 0.15 < wilson(0, need - 1)[1]
    assert f"from n = {need} evaluations" in v.note and f"about {math.ceil(need * 5 / 15)} runs" in v.note


def test_runs_to_decide_is_the_first_n_that_decides():
    """Against a brute-force scan of n with the Wilson interval at the rate held fixed."""
    rng = np.random.default_rng(5)
    for _ in range(60):
        rate, bound = rng.uniform(0, 1, 2).round(2)
        at_least = bool(rng.integers(2))
        if abs(rate - bound) < 0.05:
            continue
        n = runs_to_decide(rate, bound, at_least)
        decided = [claim_side(*wilson(rate * m, m), bound, at_least) != 0 for m in range(1, n + 1)]
        assert decided[-1] and not any(decided[:-1]), (rate, bound, at_least, n)
    assert runs_to_decide(0.9, 0.9) is None                      # the rate is the bound: never
    assert runs_to_decide(0.9, 0.8) == 62                        # exp. 2's planar 18/20 against 0.8


# --------------------------------------------------------------------------- Kaplan-Meier and log-rank

def test_kaplan_meier_by_hand():
    """10 runs; + censored:  2, 3, 3, 4+, 5, 6+, 7, 8+, 9, 10+.

    t    at risk  converged  S                       Greenwood sum
    2    10       1          9/10 = 0.9              1/90
    3     9       2          0.9 * 7/9 = 0.7         + 2/63
    5     6       1          0.7 * 5/6 = 0.5833      + 1/30
    7     4       1          0.5833 * 3/4 = 0.4375   + 1/12
    9     2       1          0.4375 / 2 = 0.21875    + 1/2

    The median is 7, the first time S <= 1/2. The band at t = 2 is 0.9^exp(-+ z sqrt(1/90) /
    ln 0.9) = [0.4730, 0.9853]: its lower edge is already below 1/2, so the interval starts at
    2; the upper edge ends at 0.5867 (t = 9) > 1/2, so it is not reached."""
    km = kaplan_meier([2, 3, 3, 4, 5, 6, 7, 8, 9, 10], [1, 1, 1, 0, 1, 0, 1, 0, 1, 0])
    assert km.times == (2, 3, 5, 7, 9) and km.at_risk == (10, 9, 6, 4, 2) and km.events == (1, 2, 1, 1, 1)
    assert km.survival == pytest.approx((0.9, 0.7, 7 / 12, 0.4375, 0.21875), abs=1e-15)
    w = Z * math.sqrt(1 / 90) / math.log(0.9)
    assert (km.lower[0], km.upper[0]) == pytest.approx((0.9 ** math.exp(-w), 0.9 ** math.exp(w)))
    assert (km.lower[0], km.upper[0]) == pytest.approx((0.4730, 0.9853), abs=1e-4)
    v9 = 1 / 90 + 2 / 63 + 1 / 30 + 1 / 12 + 1 / 2
    assert km.upper[-1] == pytest.approx(0.21875 ** math.exp(Z * math.sqrt(v9) / math.log(0.21875)))
    assert km.median == (7, 2, math.inf)
    assert km.censored == (4, 6, 8, 10) and km.at(6.5) == pytest.approx(7 / 12)
    # no censoring: the lower median of the sample; S exactly 1/2 at 5 (exact fractions, no rounding)
    assert kaplan_meier(range(1, 11), [1] * 10).median[0] == 5
    assert kaplan_meier([60] * 4, [0] * 4).median == (math.inf, math.inf, math.inf)


def _random_censored(rng, n):
    cap = int(rng.integers(8, 40))
    t = rng.integers(1, 45, size=n)
    e = (t <= cap) & (rng.random(n) > 0.15)                 # some censored before the cap too
    return np.minimum(t, cap), e


CROSS_CHECK = pytest.mark.xdist_group("scipy")   # one test process imports lifelines and scipy (some 4 s)


@CROSS_CHECK
def test_kaplan_meier_agrees_with_lifelines():
    lifelines = pytest.importorskip("lifelines")
    from lifelines.utils import median_survival_times

    rng = np.random.default_rng(22)
    compared = 0
    for _ in range(30):
        t, e = _random_censored(rng, int(rng.integers(3, 40)))
        km = kaplan_meier(t, e)
        if any(abs(v - 0.5) < 1e-9 for v in (*km.survival, *km.lower, *km.upper)):
            continue            # S exactly 1/2: lifelines' float product may land a hair above it
        fit = lifelines.KaplanMeierFitter().fit(t, e)
        ci = fit.confidence_interval_
        assert np.allclose(km.survival, fit.survival_function_.loc[list(km.times)].values[:, 0], rtol=1e-12)
        assert np.allclose(km.lower, ci.iloc[:, 0].loc[list(km.times)].values, rtol=1e-9)
        assert np.allclose(km.upper, ci.iloc[:, 1].loc[list(km.times)].values, rtol=1e-9)
        med = median_survival_times(ci)
        assert km.median == (fit.median_survival_time_, med.iloc[0, 0], med.iloc[0, 1])
        compared += 1
    assert compared >= 20


@CROSS_CHECK
def test_logrank_agrees_with_lifelines():
    stats = pytest.importorskip("lifelines.statistics")
    rng = np.random.default_rng(7)
    for _ in range(20):
        t1, e1 = _random_censored(rng, int(rng.integers(2, 30)))
        t0, e0 = _random_censored(rng, int(rng.integers(2, 30)))
        mine = logrank(t1, e1, t0, e0)
        theirs = stats.logrank_test(t1, t0, e1, e0)
        if not mine:
            continue
        assert mine.chi2 == pytest.approx(theirs.test_statistic, rel=1e-9)
        assert mine.p == pytest.approx(theirs.p_value, rel=1e-9)


def test_logrank_by_hand_and_its_hazard_ratio():
    """Group 1 converges at 1, 2; group 0 at 3, 4 (no censoring). At t = 1: 4 at risk, 2 in
    group 1, E = 1/2, V = 1/4; t = 2: 3 at risk, 1, E = 1/3, V = 2/9; t = 3 and 4: group 1 has
    left, E = V = 0. O - E = 2 - 5/6 = 7/6, V = 17/36, chi^2 = (49/36) / (17/36) = 49/17."""
    r = logrank([1, 2], [1, 1], [3, 4], [1, 1])
    assert r.chi2 == pytest.approx(49 / 17) and r.p == pytest.approx(math.erfc(math.sqrt(49 / 34)))
    assert r.hazard_ratio[0] == pytest.approx(math.exp((7 / 6) / (17 / 36)))
    assert r.hazard_ratio[1] < r.hazard_ratio[0] < r.hazard_ratio[2] and r.hazard_ratio[0] > 1     # 1 converges sooner
    assert not logrank([60, 60], [0, 0], [60], [0])                                      # nothing converged
    # Schoenfeld: 16 convergences split evenly, 80 % power at 0.05: exp(2 (1.96 + 0.84) / 4)
    assert detectable_hazard_ratio(16) == pytest.approx(math.exp(2 * (Z + 0.8416212335729143) / 4))


# --------------------------------------------------------------------------- Fisher, power, Newcombe, Holm

def test_fisher_by_hand():
    """6/10 against 10/10 (the readings study's map_kept against the default): 16 successes in 20; the
    first group's count x in 6..10 has weight C(10, x) C(10, 16 - x) = 210, 1200, 2025, 1200,
    210 of C(20, 16) = 4845. As or less likely than x = 6: x = 6 and x = 10, p = 420/4845."""
    assert fisher_exact(6, 10, 10, 10) == pytest.approx(420 / 4845, rel=1e-15)
    assert fisher_exact(5, 10, 5, 10) == 1.0
    assert fisher_exact(0, 5, 5, 5) == pytest.approx(2 / math.comb(10, 5))
    table = fisher_table(7, 5)
    assert all(table[x1, x0] == pytest.approx(fisher_exact(x1, 7, x0, 5), rel=1e-12)
               for x1 in range(8) for x0 in range(6))


@CROSS_CHECK
def test_fisher_agrees_with_scipy():
    scipy_stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(3)
    for _ in range(200):
        n1, n0 = rng.integers(1, 45, 2)
        s1, s0 = rng.integers(0, n1 + 1), rng.integers(0, n0 + 1)
        theirs = scipy_stats.fisher_exact([[s1, n1 - s1], [s0, n0 - s0]]).pvalue
        assert fisher_exact(s1, n1, s0, n0) == pytest.approx(theirs, rel=1e-9, abs=1e-14)


def test_the_smallest_detectable_difference_is_where_power_reaches_0_8():
    down, up = detectable_difference(10, 10, 1.0)
    assert up is None                               # nothing above a rate of 1
    assert fisher_power(10, 10, 1.0 - down, 1.0) >= 0.8 > fisher_power(10, 10, 1.0 - down + 0.001, 1.0)
    assert down == pytest.approx(0.581)
    # the exact power, against a simulation of the test (seeded)
    rng = np.random.default_rng(0)
    x1, x0 = rng.binomial(20, 0.3, 20_000), rng.binomial(20, 0.7, 20_000)
    simulated = np.mean(fisher_table(20, 20)[x1, x0] <= 0.05)
    assert fisher_power(20, 20, 0.3, 0.7) == pytest.approx(simulated, abs=0.015)


def test_newcombe_against_his_published_example():
    """Newcombe (1998), Statistics in Medicine 17, 873, example (a): 56/70 - 48/80, method 10."""
    d, lo, hi = newcombe(56, 70, 48, 80)
    assert d == pytest.approx(0.2) and (lo, hi) == pytest.approx((0.0524, 0.3339), abs=1e-4)


def test_holm_on_a_known_example():
    """Sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> monotone 0.06."""
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.4]) == [0.8, 0.8] and holm([0.9, 0.8]) == [1.0, 1.0]
    out = holm([0.02, math.nan, 0.04])              # nan: no test, not counted in the family
    assert out[0] == pytest.approx(0.04) and math.isnan(out[1]) and out[2] == pytest.approx(0.04)


# --------------------------------------------------------------------------- a report from a synthetic study

def _write_study(d, parts, claims):
    """results.csv and study.json of a study whose parts are {name: [(converged, cycles), ...]}."""
    d.mkdir()
    cols = ["study", "part", "cell", "scenario", "backend", "seed", "status", "converged", "winner", "winner_alpha",
            "cycles", "successes_k1", "successes_k2", "trials_k1", "trials_k2", "sim_time_s", "wall_time_s",
            "run_dir", "error"]
    with open(d / "results.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for part, runs in parts.items():
            for seed, (conv, cycles) in enumerate(runs, start=1):
                w.writerow(["s", part, f"{part}-{seed}", "paper_exp1", "planar", seed, "finished", conv,
                            2 if conv else "", "", cycles, 1, 3, cycles - 4, 4, 10.0 * cycles, 1.0,   # a trial per cycle
                            f"runs/{part}-{seed}", ""])
    (d / "study.json").write_text(json.dumps({"study": "s", "claims": claims,
                                              "parts": [{"name": p, "suitable": [2]} for p in parts]}))


def test_a_report_states_three_valued_verdicts_and_censored_runs(tmp_path):
    from mmb_lite.study.report import write_report

    default = [(True, c) for c in range(5, 15)]                       # 10/10 converge at 5..14
    variant = [(True, c) for c in (6, 8, 9, 11, 12, 20)] + [(False, 60)] * 4
    claims = [
        {"text": "the default converges", "part": "default", "kind": "converged", "at_least": 0.5},
        {"text": "the default nearly always", "part": "default", "kind": "converged", "at_least": 0.9},
        {"text": "the variant nearly always", "part": "variant", "kind": "into_suitable", "suitable": [2],
         "at_least": 0.95},
        {"text": "the variant converges less often", "part": "variant", "reference": "default", "kind": "converged"},
        {"text": "the variant is slower", "part": "variant", "reference": "default", "kind": "cycles"},
        {"text": "the twin is no different", "part": "twin", "reference": "default", "kind": "converged",
         "equivalence_margin": 0.3},
    ]
    d = tmp_path / "study"
    _write_study(d, {"default": default, "variant": variant, "twin": default}, claims)
    path, lines = write_report(d)
    text = path.read_text()
    rows = {ln.split(" | ")[0][2:]: ln for ln in text.splitlines() if ln.startswith("| the ")}
    assert "10/10 = 1.00 [0.72, 1.00] **holds** |" in rows["the default converges"]
    assert ("**not decided at n = 10** (decided from n = 35 runs if the rate stays 1.00)"
            in rows["the default nearly always"])
    assert "6/10 = 0.60 [0.31, 0.83] **does not hold**" in rows["the variant nearly always"]
    # Fisher 420/4845 = 0.087; three comparisons in the family; the twin's is p = 1
    less = rows["the variant converges less often"]
    assert "6/10 = 0.60 [0.31, 0.83] vs 10/10 = 1.00 [0.72, 1.00]: difference -0.40" in less
    assert "p = 0.087, Holm-adjusted" in less and "(of 3)" in less
    assert "Holm-adjusted 0.17 (of 3) **not detected at n = 10 vs 10** (80 % power (Fisher, α = 0.05) only " \
           "for a difference as large as -0.58 (to 0.42) from the reference's 1.00)" in less
    slower = rows["the variant is slower"]
    assert ("median 12 (95 % CI 6–not reached), 4 of 10 censored at 60 vs median 9 (95 % CI 5–12), "
            "0 of 10 censored: hazard ratio 0.29") in slower
    # log-rank p = 0.024 alone, but not after Holm over the three comparisons (0.024 x 3)
    assert "log-rank; p = 0.024, Holm-adjusted 0.072 (of 3) **not detected at n = 10 vs 10**" in slower
    assert "**does not hold** (the difference's interval lies inside ±0.3)" in rows["the twin is no different"]
    # every median counts its censored runs, in the part's table too
    assert "(6–20), 4 of 10 censored at 60 |" in text
    assert "Kaplan-Meier medians" in text and "Holm-adjusted together" in text
    assert any(ln.startswith("the variant is slower [planar]: ") for ln in lines)
    assert (d / "report-cycles.png").stat().st_size > 0


def test_a_report_on_an_unfinished_study_says_which_runs_are_not_made_yet(tmp_path):
    """study.json plans 10 + 10 planar runs and 3 + 2 on dart; only the planar ones and one
    dart run of the variant are there: the report names the 4 missing, and a claim on a
    part and backend with no run yet says so instead of showing nothing."""
    from mmb_lite.study.report import write_report

    claims = [{"text": "the default converges", "part": "default", "kind": "converged", "at_least": 0.5},
              {"text": "the variant converges", "part": "variant", "kind": "converged", "at_least": 0.5}]
    d = tmp_path / "study"
    _write_study(d, {"default": [(True, 5)] * 10, "variant": [(True, 6)] * 10}, claims)
    with open(d / "results.csv", "a", newline="") as fh:
        csv.writer(fh).writerow(["s", "variant", "variant-dart-1", "paper_exp1", "dart", 1, "finished", True, 2, "", 6,
                                 1, 3, 2, 4, 60.0, 1.0, "runs/variant-dart-1", ""])
    meta = json.loads((d / "study.json").read_text())
    meta["cells"] = [{"id": f"{p}-{s}" if b == "planar" else f"{p}-{b}-{s}", "part": p, "backend": b, "seed": s}
                     for p in ("default", "variant") for b, n in (("planar", 10), ("dart", 3 if p == "default" else 2))
                     for s in range(1, n + 1)]
    (d / "study.json").write_text(json.dumps(meta))
    text = write_report(d)[0].read_text()
    assert "21 runs (0 failed), of the study's 25: 4 not made yet (default on dart 3, variant on dart 1);" in text
    rows = {ln.split(" | ")[0][2:]: ln for ln in text.splitlines() if ln.startswith("| the ")}
    assert rows["the default converges"].endswith("**holds** | no runs yet |")
    assert rows["the variant converges"].endswith("| 1/1 = 1.00 [0.21, 1.00] **not decided at n = 1** "
                                                  "(decided from n = 4 runs if the rate stays 1.00) |")


def test_the_slower_variant_is_detected_by_log_rank_with_enough_runs(tmp_path):
    from mmb_lite.study.verdicts import judge
    from mmb_lite.study.groups import groups

    rows = [{"part": p, "backend": "planar", "status": "finished", "converged": c <= 30, "cycles": min(c, 30)}
            for p, cs in (("fast", range(3, 23)), ("slow", range(15, 55, 2))) for c in cs]
    gs = groups(rows, ["fast", "slow"], [])
    (v,) = judge([{"part": "slow", "reference": "fast", "kind": "cycles", "text": "t"}], gs, ["planar"])
    assert v["planar"].state == HOLDS and v["planar"].p_adjusted == v["planar"].p < 0.05
    assert "hazard ratio 0." in v["planar"].measured                  # < 1: the slow part converges later


# --------------------------------------------------------------------------- the claim fields

@pytest.mark.parametrize("claim, message", [
    ({"kind": "converged", "reference": "nope"}, "reference: unknown part 'nope'"),
    ({"kind": "converged", "reference": "a"}, "not compared with itself"),
    ({"kind": "success_rate", "reference": "b"}, "compares one of into_suitable, converged, cycles"),
    ({"kind": "converged", "reference": "b", "at_least": 0.9}, "at_least: a difference .* has no bound"),
    ({"kind": "converged", "reference": "b", "equivalence_margin": 0}, r"margin: expected a difference of rates in \(0"),
    ({"kind": "cycles", "reference": "b", "equivalence_margin": 0.5}, "hazard ratio > 1"),
    ({"kind": "cycles", "at_most": 0.5}, "kind: a cycles claim compares two parts"),
    ({"kind": "converged", "at_least": 0.9, "equivalence_margin": 0.1}, "only a claim with a reference part"),
    ({"kind": "converged", "at_least": True}, "exactly one of at_least / at_most"),
])
def test_claim_fields_are_checked_in_a_study_file(tmp_path, claim, message):
    from mmb_lite.study import load_study

    body = "".join(f"{k} = {json.dumps(v)}\n" for k, v in {"text": "t", "part": "a", **claim}.items())
    f = tmp_path / "s.toml"
    f.write_text('[study]\nscenario = "x.toml"\n[study.parts.a]\n[study.parts.b]\n[[study.claims]]\n' + body)
    with pytest.raises(ScenarioError, match=message):
        load_study(f)


def test_a_difference_claim_loads_and_a_bad_one_in_study_json_is_refused(tmp_path):
    from mmb_lite.study import load_study
    from mmb_lite.study.report import write_report

    f = tmp_path / "s.toml"
    f.write_text('[study]\nscenario = "x.toml"\n[study.parts.a]\n[study.parts.b]\n[[study.claims]]\n'
                 'text = "t"\npart = "b"\nreference = "a"\nkind = "cycles"\nequivalence_margin = 1.5\n')
    (c,) = load_study(f).claims
    assert c["reference"] == "a" and c["equivalence_margin"] == 1.5
    d = tmp_path / "study"
    _write_study(d, {"a": [(True, 5)], "b": [(True, 6)]},
                 [{"text": "t", "part": "b", "reference": "a", "kind": "converged", "equivalence_margin": 2}])
    with pytest.raises(ScenarioError, match=r"claims\[0\].equivalence_margin: expected a difference of rates"):
        write_report(d)
