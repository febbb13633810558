"""One grammar for keys, values and names (mmb_lite.grammar), whoever reads it.

* every key of every table of every scenario in scenarios/ (list elements included, in both
  spellings) that ``--set KEY=<its value>`` accepts, ``--grid KEY=<its value>,<another>``
  accepts, and the grid's cell resolves to the same scenario;
* a value text is read the same by ``--set`` and ``--grid``, accepted or refused alike;
* one name rule for scenario, study, part and cell names, refused with one line naming it
  (a scenario named ``-x`` at load, not only when swept);
* the module's docstring examples.

Nothing here runs a simulation.
"""

import copy
import doctest
import tomllib
from pathlib import Path

import pytest
import tomli_w

from mmb_lite import cli, grammar
from mmb_lite.errors import ScenarioError
from mmb_lite.grammar import (MAX_NAME, apply_override, format_key, is_name, override_text, parse_grid, parse_set,
                              parse_value, toml_value)
from mmb_lite.scenario import from_dict, loads
from mmb_lite.study import load_study, study_from_scenario
from mmb_lite.study.cells import cell_id as _cell_id

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
EXP1 = ROOT / "scenarios" / "paper_exp1.toml"


def test_the_docstring_examples():
    result = doctest.testmod(grammar)
    assert result.attempted >= 10 and result.failed == 0


# --------------------------------------------------------------------------- keys

def _every_key(node, path=()):
    """(path, value) of every table key and list element below ``node``, depth first."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        yield path + (k,), v
        yield from _every_key(v, path + (k,))


def _spellings(path):
    """The key as brackets (``a.b[0].c``) and as dots (``a.b.0.c``)."""
    dots = ".".join(str(p) for p in path)
    return {format_key(path), dots}


def _other(v):
    """A value different from ``v`` (of the same kind)."""
    if isinstance(v, bool):
        return not v
    if isinstance(v, (int, float)):
        return v + 1
    if isinstance(v, str):
        return v + "_2"
    if isinstance(v, list):
        return v + v[-1:] if v else [1]
    return {**v, "another_key": 1}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_key_set_accepts_the_grid_accepts_and_resolves_alike(path):
    raw = tomllib.loads(path.read_text())
    base = from_dict(raw, str(path)).to_dict()
    keys = list(_every_key(raw))
    assert len(keys) > 50 and any(isinstance(p[-1], int) for p, _ in keys)
    cells = []                          # the override of each grid's first cell
    for kpath, v in keys:
        for spelling in _spellings(kpath):
            # --set KEY=<its value>: accepted; the data (hence the resolved scenario) unchanged
            set_raw = copy.deepcopy(raw)
            assert apply_override(set_raw, f"{spelling}={toml_value(v)}", str(path)) == format_key(kpath)
            assert set_raw == raw, spelling
            # --grid KEY=<its value>,<another>: the same key, the same values
            key, values = parse_grid(f"{spelling}={toml_value(v)},{toml_value(_other(v))}")
            assert key == format_key(kpath)
            assert [toml_value(x) for x in values] == [toml_value(v), toml_value(_other(v))], spelling
            # the cell of the first value sets what the --set set
            grid_raw = copy.deepcopy(raw)
            cells.append(override_text(key, values[0]))
            apply_override(grid_raw, cells[-1], str(path))
            assert grid_raw == set_raw, spelling
    # the same data is the same resolved scenario (validated, defaults filled in): seen once
    # for all the cells' overrides together (one load per key would take seconds)
    assert from_dict(raw, str(path), overrides=cells).to_dict() == base
    assert from_dict(raw, str(path), overrides=cells[::-1]).to_dict() == base


def test_the_issue_example_sweeps(tmp_path, capsys):
    """``--grid world.chemicals.0.sigma=1,2`` (refused before) makes the cells of
    ``--set world.chemicals[0].sigma=1`` and ``=2``; two spellings of one key are one key."""
    study = study_from_scenario(EXP1, [1], [parse_grid("world.chemicals.0.sigma=1,2")])
    cells = study.cells()
    assert [c.grid for c in cells] == [(("world.chemicals[0].sigma", 1),), (("world.chemicals[0].sigma", 2),)]
    for c, sigma in zip(cells, (1, 2)):
        assert c.resolved["world"]["chemicals"][0]["sigma"] == sigma
        assert c.resolved == {**loads(EXP1.read_text(), overrides=[f"world.chemicals[0].sigma={sigma}"]).to_dict(),
                              "scenario": c.resolved["scenario"]}
    assert cli.main(["sweep", str(EXP1), "--seeds", "1", "--grid", "world.chemicals.0.sigma=1,2",
                     "--out", str(tmp_path / "o"), "--dry-run"]) == 0
    assert "2 runs" in capsys.readouterr().out
    with pytest.raises(ScenarioError, match="given twice"):
        study_from_scenario(EXP1, [1], [parse_grid("sensors[0].noise_std=0.1"), parse_grid("sensors.0.noise_std=0.2")])
    f = tmp_path / "s.toml"
    f.write_text(f'[study]\nscenario = "{EXP1}"\n'
                 'grid = { "world.chemicals[0].sigma" = [1, 2], "world.chemicals.0.sigma" = [3] }\n')
    with pytest.raises(ScenarioError, match="given twice"):
        load_study(f)
    f.write_text(f'[study]\nscenario = "{EXP1}"\ngrid = {{ "world.chemicals.0.sigma" = [1, 2] }}\n'
                 'sets = ["learner.beta=0.3 # a comment"]\n')
    with pytest.raises(ScenarioError, match="study.sets: .*text follows it"):
        load_study(f)


# --------------------------------------------------------------------------- values

VALUE_TEXTS = ["0.3", "-1", "1e5", "inf", "-inf", "nan", "true", "lri", "wave", "-x", "+1", "1.5.2", '"a b"',
               "'it'", "[1, 2]", "[]", '{plugin = "lri", beta = 0.4}', "[[1, 0], [2, 0]]", "  0.3  ",
               # refused by both
               "x/y", "0.3 # note", "0.3 4", "2024-01-01", "07:30:00", "[2024-01-01]", '"unclosed', "[1, 2",
               "", " ", "a b", "{a = 1", "1" * 5000, "[" * 3000 + "]" * 3000, "é"]


@pytest.mark.parametrize("text", VALUE_TEXTS, ids=lambda t: t[:20])
def test_a_value_reads_the_same_in_set_and_grid(text):
    try:
        want = parse_set(f"learner.beta={text}")
    except ScenarioError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("--set learner.beta=")
        with pytest.raises(ScenarioError) as grid_exc:
            parse_grid(f"learner.beta={text}")
        assert "\n" not in str(grid_exc.value) and str(grid_exc.value).startswith("--grid learner.beta=")
        return
    key, values = parse_grid(f"learner.beta={text}")
    assert (key, [toml_value(v) for v in values]) == (want[0], [toml_value(want[1])])
    assert parse_value(override_text(key, values[0]).partition("=")[2]) == want[1] or text.strip() == "nan"


def test_values_of_a_grid_are_each_one_set_value():
    assert parse_grid("x=1,abc")[1] == (1, "abc")                    # was ("1", "abc"): a number stays one
    assert parse_grid('x="a,b",c,[1, 2],{p = 1, q = [3, 4]}')[1] == ("a,b", "c", [1, 2], {"p": 1, "q": [3, 4]})
    for text, says in [("x=1,,2", "an empty value"), ("x=1,", "an empty value"), ("x=", "at least one value"),
                       ("x=a/b,c", "'a/b': expected one TOML value"), ("x=0.5,5e-1", "listed twice"),
                       ("x=1 # c,2", "text follows it"), ("x=2024-01-01,2", "date or time")]:
        with pytest.raises(ScenarioError, match=says):
            parse_grid(text)


# --------------------------------------------------------------------------- names

NAMES = {
    # accepted everywhere
    "paper_exp1": True, "a": True, "_x": True, "1x": True, "a.b": True, "a-b": True, "a=b+c": True,
    "n" * MAX_NAME: True,
    # refused everywhere
    "-x": False, "--help": False, ".x": False, ".": False, "..": False, "../x": False, "a/b": False,
    "a b": False, "a\nb": False, "a\x00b": False, "": False, "n" * (MAX_NAME + 1): False, "é": False,
    "a,b": False, "+x": False, "=x": False, "a*": False,
}


def _scenario_name(name):
    return loads(EXP1.read_text(), overrides=[override_text("scenario.name", name)]).name


def _study_name(name, tmp_path):
    f = tmp_path / "study.toml"
    f.write_text(tomli_w.dumps({"study": {"name": name, "scenario": str(EXP1)}}))
    return load_study(f).name


def _part_name(name, tmp_path):
    f = tmp_path / "study.toml"
    f.write_text(tomli_w.dumps({"study": {"name": "s", "scenario": str(EXP1), "parts": {name: {"seeds": [1]}}}}))
    return load_study(f).parts[0].name


def _sweep_name(name, tmp_path):
    return study_from_scenario(EXP1, [1], name=name).name


@pytest.mark.parametrize("name", list(NAMES), ids=lambda n: repr(n)[:24])
def test_one_name_rule_for_scenario_study_part_and_cell(name, tmp_path):
    assert is_name(name) is NAMES[name]
    for what in (_scenario_name, _study_name, _part_name, _sweep_name):
        args = (name,) if what is _scenario_name else (name, tmp_path)
        if NAMES[name]:
            assert what(*args) == name, what.__name__
        else:
            with pytest.raises(ScenarioError, match="expected a name of letters, digits") as exc:
                what(*args)
            assert "\n" not in str(exc.value), what.__name__
    if NAMES[name]:                     # a cell's id, made from its part's name, is a name
        for grid in ((), (("protocol.epochs", 3),), (("reward.units", ["I1", "1/I1", "x" * 200]),)):
            cid = _cell_id(name, "planar", 2**63 - 1, grid)
            assert is_name(cid) and is_name(cid + "-0123abcd"), cid


def test_a_scenario_named_dash_x_is_refused_at_load_by_every_command(tmp_path, capsys):
    bad = tmp_path / "s.toml"
    bad.write_text(EXP1.read_text().replace('name = "paper_exp1"', 'name = "-x"', 1))
    for argv in (["validate", str(bad)], ["run", str(bad), "--out", str(tmp_path / "o"), "--quiet"],
                 ["sweep", str(bad), "--seeds", "1", "--out", str(tmp_path / "st"), "--dry-run"],
                 ["validate", str(EXP1), "--set", "scenario.name=-x"]):
        capsys.readouterr()
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "scenario.name: expected a name" in err[0] and "'-x'" in err[0], err
    assert not (tmp_path / "o").exists() and not (tmp_path / "st").exists()


def test_cell_ids_of_a_real_study_are_names():
    study = study_from_scenario(EXP1, [1, 2], [parse_grid("world.target=[3, 0],[3, 1.5],[-2, 1e-3]"),
                                               parse_grid("learner.beta=0.3,0.5"), parse_grid("protocol.epochs=3")])
    ids = [c.id for c in study.cells()]
    assert len(ids) == 12 and len(set(ids)) == 12 and all(is_name(i) for i in ids)
    assert ids[0] == "paper_exp1-planar-1-world.target=_3_0_-learner.beta=0.3-protocol.epochs=3"
