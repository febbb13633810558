"""Scenario files: round trip, every class of validation error, overrides, plugins."""

import dataclasses
import functools
import json
import subprocess
import sys
import textwrap
import tomllib
from importlib import metadata

import numpy as np
import pytest
import tomli_w

from helpers import SCENARIOS
from mmb_lite import cli
from mmb_lite.errors import ScenarioError, UnknownPluginError
from mmb_lite.plugins import Registry
from mmb_lite.scenario import load, loads


def test_round_trip_of_a_full_scenario(exp1_path, tmp_path):
    sc = load(exp1_path)
    text = sc.to_toml()
    again = loads(text, source="resolved.toml")
    assert again.to_dict() == sc.to_dict()
    assert dataclasses.replace(again, source=sc.source) == sc       # equal in every table
    assert again != sc.replace(["learner.beta=0.3"])                  # (and equality can fail)
    # the resolved file names every default explicitly
    data = tomllib.loads(text)
    assert data["behavior"]["neurons"] == 12
    assert data["learner"]["beta"] == 0.5 and data["learner"]["gamma"] == 0.6
    assert data["reward"]["instantiations"][5] == [0, 1, 1, 0]
    assert data["robot"]["leg_reach_m"] == pytest.approx(0.14)


def _write(tmp_path, data, name="s.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def _validate(path, capsys, *extra):
    code = cli.main(["validate", str(path), *extra])
    err = capsys.readouterr().err.strip()
    return code, err


def _mutated(exp1_path, mutate):
    data = tomllib.loads(exp1_path.read_text())
    mutate(data)
    return data


CASES = [
    # (description, mutation, key path named, words expected in the message)
    ("unknown top-level table", lambda d: d.update(extra={"a": 1}), "extra", "unknown table"),
    ("unknown key (typo)", lambda d: d["learner"].update(betta=0.3), "learner.betta", "unknown key"),
    ("typo in a plugin's key", lambda d: d["behavior"].update(nuerons=3), "behavior.nuerons", "unknown key"),
    ("string where a number is expected", lambda d: d["learner"].update(beta="0.5"), "learner.beta", "expected a number"),
    ("NaN", lambda d: d["world"]["chemicals"][0].update(sigma=float("nan")), "world.chemicals[0].sigma", "expected a number"),
    ("inf", lambda d: d["protocol"].update(t_max_s=float("inf")), "protocol.t_max_s", "expected a number"),
    ("probability out of range", lambda d: d["learner"].update(beta=1.5), "learner.beta", "(0, 1)"),
    ("stop probability out of range", lambda d: d["learner"].update(stop_probability=1.0), "learner.stop_probability", "(0, 1)"),
    ("rate out of range", lambda d: d["behavior"].update(learning_rate=-0.1), "behavior.learning_rate", "[0, 1]"),
    ("count out of range", lambda d: d["protocol"].update(epochs=0), "protocol.epochs", "integer"),
    ("non-integer count", lambda d: d["behavior"].update(neurons=2.5), "behavior.neurons", "integer"),
    ("zero sigma", lambda d: d["world"]["chemicals"][0].update(sigma=0.0), "world.chemicals[0].sigma", "(0,"),
    ("negative time", lambda d: d["protocol"].update(t_max_s=-1.0), "protocol.t_max_s", "(0,"),
    ("wrong vector length", lambda d: d["world"].update(target=[1.0]), "world.target", "list of 2"),
    ("sensor of a missing chemical", lambda d: d.update(sensors=[{"chemical": "I3"}]), "sensors[0].chemical", "name of a chemical"),
    ("input of a missing chemical", lambda d: d["behavior"].update(inputs=["I1", "CO2"]), "behavior.inputs[1]", "name of a chemical"),
    ("reward unit naming no chemical", lambda d: d["reward"].update(units=["I1", "1/I9"]), "reward.units[1]", "names no chemical"),
    ("malformed reward unit", lambda d: d["reward"].update(units=["I1", "1/"]), "reward.units[1]", "unit like"),
    ("instantiation of the wrong length", lambda d: d["reward"]["instantiations"].__setitem__(2, [1, 0, 0]), "reward.instantiations[2]", "list of 4"),
    ("instantiation violating exclusivity", lambda d: d["reward"]["instantiations"].__setitem__(0, [1, 0, 1, 0]), "reward.instantiations[0]", "exclusivity"),
    ("all-zero instantiation", lambda d: d["reward"]["instantiations"].__setitem__(0, [0, 0, 0, 0]), "reward.instantiations[0]", "all-zero"),
    ("unknown learner plugin", lambda d: d["learner"].update(plugin="qlearning"), "learner.plugin", "available: lrep, lri, lrp, pursuit"),
    ("unknown field plugin", lambda d: d["world"]["chemicals"][1].update(field="laser"), "world.chemicals[1].field", "available:"),
    ("unknown backend", lambda d: d["scenario"].update(backend="mujoco"), "scenario.backend", "available: dart, planar"),
    ("unknown gait", lambda d: d["cpg"].update(gait="gallop"), "cpg.gait", "'tripod'"),
    ("CPG with no limit cycle", lambda d: d["cpg"].update(mu=0.7), "cpg", "no limit cycle"),
    ("missing required key", lambda d: d["scenario"].pop("name"), "scenario.name", "missing"),
    ("duplicate chemical", lambda d: d["world"]["chemicals"][1].update(name="I1"), "world.chemicals[1].name", "duplicate"),
]


@pytest.mark.parametrize("desc,mutate,key,words", CASES, ids=[c[0] for c in CASES])
def test_every_validation_error_is_one_line_with_file_and_key(desc, mutate, key, words, exp1_path, tmp_path, capsys):
    path = _write(tmp_path, _mutated(exp1_path, mutate))
    code, err = _validate(path, capsys)
    assert code == 2
    assert err.count("\n") == 0, err
    assert err.startswith(f"error: {path}: {key}:"), err
    assert words in err
    assert "Traceback" not in err


def test_malformed_toml_and_missing_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[scenario\nname = 1")
    code, err = _validate(bad, capsys)
    assert code == 2 and "not valid TOML" in err and str(bad) in err
    code, err = _validate(tmp_path / "nope.toml", capsys)
    assert code == 2 and "no such scenario file" in err


def test_set_overrides_apply_and_are_validated(exp1_path, capsys):
    sc = load(exp1_path, overrides=["learner.beta=0.3", "world.chemicals[0].sigma=2"])
    assert sc.learner.params == {"beta": 0.3, "gamma": 0.6}
    assert sc.world.chemicals[0].params["sigma"] == 2.0
    # a whole table as a TOML inline table; a bare word is a string
    sc = load(exp1_path, overrides=["learner={plugin = 'lri', beta = 0.4}", "cpg.gait=wave"])
    assert sc.learner.plugin == "lri" and sc.learner.params == {"beta": 0.4} and sc.cpg.gait == "wave"
    # switching the plugin alone leaves the old plugin's keys behind: named, not dropped
    with pytest.raises(ScenarioError, match="learner.gamma: unknown key for learners plugin 'lri'"):
        load(exp1_path, overrides=["learner.plugin=lri"])
    code = cli.main(["validate", str(exp1_path), "--set", "learner.beta=2"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err == f"error: {exp1_path} (--set learner.beta=2): learner.beta: expected a number in (0, 1), got 2"
    code = cli.main(["validate", str(exp1_path), "--set", "protocol.epochz=3"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "(--set protocol.epochz=3): protocol.epochz: unknown key" in err
    code = cli.main(["validate", str(exp1_path), "--set", "no-equals-sign"])
    assert code == 2 and "expected key.path=value" in capsys.readouterr().err


def test_run_rejects_bad_input_before_writing(exp1_path, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text('{"old": true}')
    code = cli.main(["run", str(exp1_path), "--out", str(out), "--set", "protocol.epochs=-1", "--quiet"])
    assert code == 2
    assert (out / "summary.json").read_text() == '{"old": true}'
    code = cli.main(["run", str(exp1_path), "--backend", "nope", "--out", str(out), "--quiet"])
    assert code == 2 and "unknown backends plugin 'nope'" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


TOY_MODULE = textwrap.dedent('''
    from mmb_lite.params import Param
    from mmb_lite.learning.automata import LinearRewardPenalty

    class ToyLearner(LinearRewardPenalty):
        """A third-party learner."""
        PARAMS = (Param("beta", float, 0.2, "step", low=0.0, high=1.0, low_open=True, high_open=True),
                  Param("patience", int, 3, "cycles", low=1))

        def __init__(self, M, rng, stop_probability=0.9, beta=0.2, patience=3):
            super().__init__(M, rng, stop_probability, beta=beta, gamma=0.0)
            self.patience = patience
''')


def test_third_party_plugin_through_an_entry_point(exp1_path, tmp_path, monkeypatch):
    (tmp_path / "toy_plugin.py").write_text(TOY_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    installed = [ep for g in ("backends", "cpg", "behaviors", "learners", "fields", "critics")
                 for ep in metadata.entry_points(group=f"mmb_lite.{g}")]
    toy = metadata.EntryPoint(name="toy", value="toy_plugin:ToyLearner", group="mmb_lite.learners")
    reg = Registry(installed + [toy])
    assert "toy" in reg.names("learners")
    sc = load(exp1_path, overrides=["learner={plugin = 'toy', patience = 5}"], reg=reg)
    assert sc.learner.plugin == "toy" and dict(sc.learner.params) == {"beta": 0.2, "patience": 5}
    with pytest.raises(ScenarioError, match=r"learner.patience: expected an integer in \[1, inf\), got 0"):
        load(exp1_path, overrides=["learner={plugin = 'toy', patience = 0}"], reg=reg)
    with pytest.raises(ScenarioError, match="learner.gamma: unknown key"):
        load(exp1_path, overrides=["learner={plugin = 'toy', gamma = 0.1}"], reg=reg)
    # the built-in registry does not know it
    with pytest.raises(UnknownPluginError, match="unknown learners plugin 'toy'"):
        load(exp1_path, overrides=["learner.plugin=toy"])


def test_a_plugin_registered_for_a_block_is_there_only_in_the_block(exp1_path, tmp_path, monkeypatch):
    from mmb_lite import plugins

    (tmp_path / "toy_plugin.py").write_text(TOY_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    before = plugins.registry()
    with plugins.registered("learners", "toy", "toy_plugin:ToyLearner") as info:
        assert info.target == "toy_plugin:ToyLearner" and "toy" in plugins.registry().names("learners")
        sc = load(exp1_path, overrides=["learner={plugin = 'toy', patience = 5}"])     # the default registry
        assert dict(sc.learner.params) == {"beta": 0.2, "patience": 5}
        assert plugins.registry().names("backends") == before.names("backends")       # the installed ones stay
    assert plugins.registry() is before and "toy" not in before.names("learners")
    with pytest.raises(UnknownPluginError, match="unknown learners plugin 'toy'"):
        load(exp1_path, overrides=["learner.plugin=toy"])
    with pytest.raises(RuntimeError), plugins.registered("learners", "toy", "toy_plugin:ToyLearner"):
        raise RuntimeError                                  # unregistered when the block fails too
    assert plugins.registry() is before
    with pytest.raises(ValueError, match="'lrp' is already registered"):
        with plugins.registered("learners", "lrp", "toy_plugin:ToyLearner"):    # an installed one is not shadowed
            pass
    with pytest.raises(UnknownPluginError, match="unknown plugin group 'learner'"):
        with plugins.registered("learner", "toy", "toy_plugin:ToyLearner"):
            pass
    assert plugins.registry() is before


@functools.cache
def _fresh_process_modules() -> dict:
    """In one fresh Python: which of dartpy and pymunk are loaded after ``import mmb_lite,
    mmb_lite.scenario``, and which after ``mmb-lite validate`` of paper_exp1 (and its exit code)."""
    code = textwrap.dedent(f"""
        import json, sys
        heavy = lambda: sorted(m for m in ("dartpy", "pymunk") if m in sys.modules)
        import mmb_lite, mmb_lite.scenario
        imported = heavy()
        from mmb_lite import cli
        code = cli.main(["validate", {str(SCENARIOS / "paper_exp1.toml")!r}])
        print(json.dumps({{"import": imported, "validate": heavy(), "validate_exit": code}}))
    """)
    done = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


FRESH_PROCESS = pytest.mark.xdist_group("scenario-fresh-process")     # one test process starts the fresh Python


@FRESH_PROCESS
def test_import_does_not_load_dartpy_or_physics():
    assert _fresh_process_modules()["import"] == []


def test_plugins_command_lists_every_group(capsys):
    assert cli.main(["plugins"]) == 0
    out = capsys.readouterr().out
    for group in ("backends", "cpg", "behaviors", "learners", "fields", "critics"):
        assert f"[mmb_lite.{group}]" in out
    for name in ("planar", "dart", "cnn", "phase", "motor_map", "lrp", "lri", "lrep", "pursuit",
                 "gaussian", "constant", "plume", "distance"):
        assert f"  {name} " in out
    assert "beta = 0.5" in out and "(mmb-lite)" in out


@FRESH_PROCESS
def test_planar_validation_does_not_import_dartpy():
    fresh = _fresh_process_modules()
    assert fresh["validate_exit"] == 0 and "dartpy" not in fresh["validate"]


def test_every_built_in_plugin_takes_its_defaults_from_its_params():
    """A plugin states each default once: in PARAMS (a constructor default for a declared
    name must not exist, or must be the same value)."""
    import inspect

    reg = Registry()
    checked = 0
    for group in ("backends", "cpg", "behaviors", "learners", "fields", "critics"):
        for name in reg.names(group):
            cls = reg.load(group, name)
            signature = inspect.signature(cls.__init__).parameters
            for p in cls.PARAMS:
                if p.name in signature and signature[p.name].default is not inspect.Parameter.empty:
                    assert signature[p.name].default == p.default, (group, name, p.name)
                else:
                    assert any(v.kind is inspect.Parameter.VAR_KEYWORD for v in signature.values()), (group, name)
                checked += 1
    assert checked > 40
    from mmb_lite.control.motor_map import MotorMap
    from mmb_lite.world.fields import Gaussian

    rng = np.random.default_rng(0)
    assert MotorMap(1, rng).neurons == 12 and MotorMap(1, rng, neurons=5).neurons == 5
    with pytest.raises(TypeError, match="nuerons"):
        MotorMap(1, rng, nuerons=5)                         # a typo is an error, not ignored
    with pytest.raises(TypeError, match="center"):
        Gaussian(peak=2.0)                                  # a required parameter
