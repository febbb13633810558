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
