"""The Gymnasium environment mmb_lite/PursuingTarget-v0: the checker, seeding, vector
environments, that a step is the run's decision, and bad arguments."""

import functools
import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

import mmb_lite
from mmb_lite import training
from mmb_lite.envs import PURSUING_TARGET
from mmb_lite.envs.pursuing_target import PursuingTargetEnv
from mmb_lite.errors import ScenarioError
from mmb_lite.experiment import Experiment

from helpers import ROOT, SCENARIOS

EXP2 = SCENARIOS / "paper_exp2.toml"       # detector 2 is noisy: seeding matters


def make(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")    # gymnasium's advice on unbounded readings and radians
        return gymnasium.make(PURSUING_TARGET, **kw)


def rollout(env, seed, steps, actions_seed=0):
    """(observations, rewards, terminated, truncated, poses) of ``steps`` steps from reset(seed)."""
    rng = np.random.default_rng(actions_seed)
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, info["pose"])]
    for _ in range(steps):
        obs, r, te, tr, info = env.step(rng.uniform(-np.pi, np.pi, 1).astype(np.float32))
        out.append((obs, r, te, tr, info["pose"]))
        if te or tr:
            obs, info = env.reset()
            out.append((obs, 0.0, False, False, info["pose"]))
    return out


def same(a, b) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(x[0], y[0]) and x[1:4] == y[1:4] and np.array_equal(x[4], y[4]) for x, y in zip(a, b))


def test_import_mmb_lite_registers_the_environment():
    assert PURSUING_TARGET in gymnasium.registry
    env = make()
    assert isinstance(env.unwrapped, PursuingTargetEnv)
    assert env.unwrapped.scenario.name == "paper_exp1"       # the default scenario
    assert env.unwrapped.detectors == ("I1", "I2") and env.unwrapped.alpha is None
    assert make(reward=2).unwrapped.alpha == make(reward=(0, 0, 1, 0)).unwrapped.alpha == (0, 0, 1, 0)
    mmb_lite.envs.register()                                  # a second registration does nothing
    assert gymnasium.registry[PURSUING_TARGET].entry_point.endswith(":PursuingTargetEnv")


@pytest.mark.parametrize("kw", [{}, {"scenario": str(EXP2), "reward": 2, "observe_heading": True}],
                         ids=["exp1-distance", "exp2-R2-heading"])
def test_passes_gymnasiums_env_checker(kw):
    env = make(**kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == ((4,) if kw else (2,))


def test_a_seeded_rollout_reproduces_exactly():
    # exp2: detector 2 is noisy and the starts are jittered, so every stream is exercised
    a = rollout(make(scenario=str(EXP2)), seed=11, steps=16)
    b = rollout(make(scenario=str(EXP2)), seed=11, steps=16)
    assert same(a, b)
    env = make(scenario=str(EXP2))
    rollout(env, seed=3, steps=5)                             # whatever ran before, reset(seed) starts anew
    assert same(rollout(env, seed=11, steps=16), a)
    _, info = env.reset(seed=12)
    assert not np.array_equal(a[0][4], info["pose"])          # another seed, another start
    assert len({float(x[0][1]) for x in a}) > 10               # I2's reading is noisy: the noise stream is seeded


def test_a_step_is_the_runs_decision():
    """The environment's episode under a constant set-point is the run's evaluation of a
    behaviour that always outputs it: the same trace, point for point."""

    heading = np.float32(-0.2)                                 # about the target's bearing from the start

    class Constant:
        def reset(self, first_input): ...
        def act(self, x, explore=True): return float(heading), 0
        def learn(self, *a): return False

    env = make(reward=5).unwrapped
    obs, info = env.reset(seed=4, options={"start": (0.0, 0.5, 90.0)})
    while True:
        obs, r, te, tr, info = env.step(np.array([heading]))
        i1, i2 = env._reading                                  # R_5 = -(1/I1)^2 - (1/I2)^2, eq. (1), alpha (0,0,1,1),
        assert r == pytest.approx((-(1 / i1) ** 2 - (1 / i2) ** 2) * info["decision_time_s"], rel=1e-12)   # for its time
        if te or tr:
            break
    exp = Experiment(env.scenario, seed=4)
    exp.behavior = Constant()
    times, poses = exp.evaluate((0.0, 0.5, math.radians(90.0)), 1)
    t_env, p_env = env.world.trace.arrays()
    assert np.array_equal(times, t_env) and np.array_equal(poses, p_env)
    assert te and info["success"] and info["distance_m"] <= env.scenario.protocol.d_threshold_m
    assert info["sim_time_s"] == pytest.approx(times[-1])


def test_a_body_frame_action_is_a_turn_from_the_heading_at_the_decision():
    """frame="body" reads the action as a Motor Map with output = "relative" is read: from
    heading 90 deg a turn of -90 deg is the world set-point 0, and the episodes are the same."""
    paths = []
    for frame, first, then in (("world", 0.0, 0.0), ("body", -np.pi / 2, 0.0)):
        env = make(frame=frame).unwrapped
        env.reset(seed=6, options={"start": (0.0, 0.0, 90.0)})
        env.step(np.array([first]))
        for _ in range(3):
            if frame == "body":            # keep the world heading 0: turn by minus the heading now
                then = -float(env.exp.cosim.backend.pose()[2])
            env.step(np.array([then]))
        paths.append(env.trace)
    (t_w, p_w), (t_b, p_b) = paths
    assert np.array_equal(t_w, t_b) and np.array_equal(p_w, p_b)
    assert abs(p_b[-1, 2]) < math.radians(5) and p_b[-1, 0] > 0.5            # it turned east and walked there


def test_walking_away_is_truncated_at_t_max_and_judged_a_failure():
    env = make(overrides=["protocol.t_max_s=8"]).unwrapped
    env.reset(seed=2, options={"start": (0.0, 0.0, 180.0)})
    total, rewards, durations = 0.0, [], []
    while True:
        obs, r, te, tr, info = env.step(np.array([np.pi], np.float32))
        total += info["decision_time_s"]
        rewards.append(r)
        durations.append(info["decision_time_s"])
        assert r == -info["distance_m"] * info["decision_time_s"]   # the distance reward, for the decision's time
        if te or tr:
            break
    assert tr and not te and not info["success"]
    h = env.exp.cosim.h                                        # the episode ends at the first communication point >= t_max
    assert 8.0 <= info["sim_time_s"] < 8.0 + h and total == pytest.approx(info["sim_time_s"], abs=1e-9)
    assert rewards[-1] / durations[-1] < rewards[0] / durations[0] < -2.5     # it walked away from the target
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.array([0.0], np.float32))
    env = make(overrides=["protocol.t_max_s=8"], time_weighted=False).unwrapped
    env.reset(seed=2, options={"start": (0.0, 0.0, 180.0)})
    _, r, _, _, info = env.step(np.array([np.pi], np.float32))
    assert r == -info["distance_m"]                            # once per decision


VECTOR_KW = {"scenario": str(EXP2), "observe_heading": True}
VECTOR_ACTIONS = np.array([[0.0], [1.5]], np.float32)


@functools.cache
def _single_env_steps(i: int, steps: int = 6):
    """A single env seeded 21 + i under copy i's constant action: its first observation and
    (observation, reward, terminated, truncated) of each step. Both vector tests compare with it."""
    env = make(**VECTOR_KW)
    o, _ = env.reset(seed=21 + i)
    return o, [env.step(VECTOR_ACTIONS[i])[:4] for _ in range(steps)]


@pytest.mark.xdist_group("gym-vector")     # one test process steps the single environments once
@pytest.mark.parametrize("vector", [SyncVectorEnv, AsyncVectorEnv])
def test_vector_environments_step_each_copy_as_its_own_seed(vector):
    venv = vector([lambda: make(**VECTOR_KW) for _ in range(2)])
    try:
        obs, _ = venv.reset(seed=21)
        got = [venv.step(VECTOR_ACTIONS) for _ in range(6)]
    finally:
        venv.close()
    for i in range(2):                                         # copy i is a single env seeded 21 + i
        o0, single = _single_env_steps(i)
        assert np.array_equal(obs[i], o0)
        for (step_obs, step_r, te, tr, _), (o, r, e, t) in zip(got, single, strict=True):
            assert np.array_equal(step_obs[i], o) and step_r[i] == r
            assert not (e or t)                                # 6 decisions do not reach the target from 2.5 m


@pytest.mark.parametrize("kw, says", [
    ({"reward": "speed"}, "reward: expected 'distance' or an instantiation"),
    ({"reward": 9}, "got 9"),
    ({"reward": (1, 0, 1, 0)}, "got (1, 0, 1, 0)"),           # I1 and 1/I1 together: not an instantiation
    ({"reward": True}, "got True"),
    ({"backend": "nope"}, "backend: unknown backends plugin 'nope'"),
    ({"scenario": "scenarios/no_such.toml"}, "no such scenario file"),
    ({"scenario": 3}, "scenario: expected a scenario file"),
    ({"overrides": ["protocol.t_max_s=-1"]}, "protocol.t_max_s"),
    ({"overrides": "protocol.t_max_s=3"}, "overrides: expected a list"),
    ({"observe_heading": "yes"}, "observe_heading: expected True or False"),
    ({"render_mode": "human"}, "render_mode: expected None"),
    ({"frame": "robot"}, "frame: expected 'world' or 'body'"),
    ({"time_weighted": 1}, "time_weighted: expected True or False"),
])
def test_bad_arguments_are_one_clear_line(kw, says):
    with pytest.raises(ScenarioError) as err:
        make(**kw)
    assert says in str(err.value) and "\n" not in str(err.value)


def test_bad_reset_and_step_arguments():
    env = make().unwrapped
    with pytest.raises(ScenarioError, match="seed: expected an integer"):
        env.reset(seed=-1)
    with pytest.raises(ScenarioError, match=r"options.start: expected three finite numbers"):
        env.reset(options={"start": (0.0, math.nan, 0.0)})
    with pytest.raises(ScenarioError, match=r"options.start"):
        env.reset(options={"start": "abc"})
    env.reset(seed=1)
    with pytest.raises(ValueError, match="one finite heading"):
        env.step(np.array([np.nan], np.float32))


def test_the_3d_robot_is_an_option():
    pytest.importorskip("dartpy")
    env = make(backend="dart").unwrapped
    obs, info = env.reset(seed=1, options={"start": (0.0, 0.0, 0.0)})
    obs2, r, te, tr, info2 = env.step(np.array([0.0], np.float32))
    assert env.backend_name == "dart" and type(env.exp.cosim.backend).__name__ == "DartBackend"
    assert obs2[0] > obs[0] and info2["distance_m"] < info["distance_m"] - 0.1   # one stride toward the source


# ---------------------------------------------------------------------- examples/ppo_pursuit.py

def _ppo_example():
    import importlib.util

    spec = importlib.util.spec_from_file_location("ppo_pursuit", ROOT / "examples" / "ppo_pursuit.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("argv, says", [
    (["--steps", "0"], "--steps: expected a positive integer"),
    (["--rate", "1.5"], "--rate: expected a success rate"),
    (["--reward", "fast"], "--reward: expected an instantiation k or 'distance'"),
    (["--reward", "9"], "reward: expected 'distance' or an instantiation"),
    (["--scenario", "scenarios/none.toml"], "no such scenario file"),
])
def test_the_ppo_example_refuses_bad_input_before_any_work(argv, says, capsys):
    assert _ppo_example().main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and says in err and err.count("\n") == 1


def test_the_ppo_example_keeps_a_file_it_did_not_write(tmp_path, capsys):
    (tmp_path / "ppo.json").write_text("mine")
    assert _ppo_example().main(["--steps", "1", "--out", str(tmp_path)]) == 2
    assert "ppo.json" in capsys.readouterr().err and (tmp_path / "ppo.json").read_text() == "mine"


@pytest.mark.slow
def test_the_ppo_example_trains_judges_and_writes_the_grid(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "ppo"
    assert _ppo_example().main(["--steps", "128", "--envs", "2", "--n-steps", "64", "--checks", "2",
                                "--bearings", "2", "--headings", "1", "--distances", "2.5", "--out", str(out)]) == 0
    import json

    summary = json.loads((out / "ppo.json").read_text())
    assert [c["steps"] for c in summary["curve"]] == [0, 128]      # the untrained policy, then after the update
    assert summary["curve"][1]["sim_time_s"] > 128 * 0.6            # every decision is at least a stride of 0.667 s
    assert {p.name for p in out.iterdir()} >= {"ppo.json", "evaluation.csv", "evaluation.json", "evaluation.png"}
