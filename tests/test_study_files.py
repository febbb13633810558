"""Every study file shipped in ``studies/`` is a valid study: it loads, every one of its
cells is a valid scenario, and every claim names a part it has (a study that would fail
hours into its sweep fails here)."""

from pathlib import Path

import pytest

from mmb_lite.study import load_study

from helpers import ROOT

STUDY_FILES = sorted((ROOT / "studies").glob("*.toml"))


def test_the_studies_folder_holds_the_study_files():
    assert {p.stem for p in STUDY_FILES} >= {"reproduction", "memory", "readings", "exp2_geometry", "sensitivity"}


@pytest.mark.parametrize("path", STUDY_FILES, ids=[p.stem for p in STUDY_FILES])
def test_a_shipped_study_loads_and_every_cell_is_a_valid_run(path: Path):
    study = load_study(path)
    cells = study.cells()                          # raises on a cell that is not a valid scenario
    assert cells and len({c.id for c in cells}) == len(cells)
    parts = {p.name for p in study.parts}
    assert parts == {c.part for c in cells}
    for claim in study.claims:
        assert claim["part"] in parts and claim.get("reference", claim["part"]) in parts, claim


def test_the_sensitivity_study_changes_one_constant_per_part():
    """studies/sensitivity.toml: beta, gamma, the stop probability and the epochs per cycle,
    each on the same held-out seeds as its default part, with a claim per part and kind."""
    study = load_study(ROOT / "studies" / "sensitivity.toml")
    default = next(p for p in study.parts if p.name == "default")
    changed = {p.name: set(p.sets) - set(default.sets) for p in study.parts if p.name != "default"}
    assert all(len(c) == 1 for c in changed.values()), changed
    keys = {next(iter(c)).split("=")[0] for c in changed.values()}
    assert keys == {"learner.beta", "learner.gamma", "learner.stop_probability", "protocol.epochs"}
    assert all(p.seeds == default.seeds for p in study.parts) and str(default.seeds) == "21-40"
    assert {(c["part"], c["kind"]) for c in study.claims} == {(n, k) for n in changed for k in ("into_suitable", "cycles")}
