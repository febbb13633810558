"""``mmb-lite run --resume``: a run killed or interrupted at a cycle boundary (or inside a
cycle) continues to exactly the uninterrupted run's events and summary."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mmb_lite import assembly, checkpoint, cli
from mmb_lite.experiment import Experiment, resume
from mmb_lite.rng import Streams
from mmb_lite.runlog import read_run, strip_wall_times
from mmb_lite.scenario import load

pytestmark = pytest.mark.xdist_group("resume")     # one test process: the reference run is made once

TINY = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=2", "protocol.t_max_s=3",
        "protocol.max_cycles=6", "protocol.start_jitter=[0.5, 30.0]"]


def _cycles_done(out) -> int:
    """The cycles a live run's summary says are committed (0 before it is written)."""
    try:
        return json.loads((out / "summary.json").read_text())["cycles"]
    except (OSError, ValueError, KeyError):
        return 0


def _same_run(a, b):
    ra, rb = read_run(a), read_run(b)
    assert ra.status == rb.status == "finished"
    assert strip_wall_times(ra.event_records()) == strip_wall_times(rb.event_records())
    sa, sb = ({k: v for k, v in r.summary_record().items() if not k.startswith("wall") and k != "run_id"}
              for r in (ra, rb))
    assert sa == sb
    for key in ("k", "start", "paths", "sim_time", "input_weights", "output_weights"):
        assert np.array_equal(ra.arrays[key], rb.arrays[key]), key


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run (noisy sensor and a stuck fault, so their state matters too)."""
    from helpers import SCENARIOS

    out = tmp_path_factory.mktemp("ref") / "run"
    sc = load(SCENARIOS / "paper_exp1.toml", overrides=TINY + [
        "sensors=[{chemical = 'I2', noise_std = 0.05, faults = [{kind = 'stuck', start_cycle = 3}]}]"])
    Experiment(sc, seed=4).run(out=str(out))
    return sc, out


@pytest.mark.parametrize("stop_after", [1, 4])
def test_interrupted_run_resumes_to_the_same_result(reference, tmp_path, monkeypatch, stop_after):
    sc, ref = reference
    out = tmp_path / "run"
    real = Experiment.run_cycle

    def interrupt(self, cycle):
        if cycle == stop_after + 1:
            raise KeyboardInterrupt
        return real(self, cycle)

    monkeypatch.setattr(Experiment, "run_cycle", interrupt)
    with pytest.raises(KeyboardInterrupt):
        Experiment(sc, seed=4).run(out=str(out))
    rec = read_run(out)
    assert rec.status == "interrupted" and len(rec.cycles) == stop_after
    monkeypatch.setattr(Experiment, "run_cycle", real)
    resume(out)
    _same_run(ref, out)


def test_sigkill_at_a_random_instant_then_resume(reference, tmp_path):
    """kill -9 while the run writes; every file parses, the reader sees complete cycles only,
    and --resume reaches the uninterrupted result (the reference run, its scenario as the
    run directory saved it)."""
    _, ref = reference
    args = ["run", str(ref / "scenario.toml"), "--seed", "4", "--quiet"]
    out = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen([sys.executable, "-m", "mmb_lite", *args, "--out", str(out)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    rng = random.Random()
    target = rng.randint(1, 4)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if _cycles_done(out) >= target:
            time.sleep(rng.uniform(0.0, 0.3))        # somewhere inside the next cycle
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    rec = read_run(out)                               # parses; consistent
    assert rec.status in ("killed", "finished")
    assert len(rec.cycles) == len(rec.arrays["k"])
    if rec.status == "killed":
        assert cli.main(["plot", str(out)]) == 0      # draws what exists
        assert cli.main(["run", "--resume", str(out), "--quiet"]) == 0
    _same_run(ref, out)


@pytest.mark.slow
def test_sigterm_is_recorded_as_interrupted(exp1_path, tmp_path):
    out = tmp_path / "run"
    args = ["run", str(exp1_path), "--quiet", "--out", str(out)]
    for ov in TINY:
        args += ["--set", ov]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen([sys.executable, "-m", "mmb_lite", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and _cycles_done(out) < 1:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    rec = read_run(out)
    if rec.status == "finished":            # it was quicker than the signal
        return
    assert proc.returncode == 143 and rec.status == "interrupted", (proc.returncode, err)
    assert f"mmb-lite run --resume {out}" in err and "Traceback" not in err
    assert (out / "arrays.npz").is_file() and len(read_run(out).arrays["k"]) == len(rec.cycles)


def test_resume_refuses_another_scenario_and_a_finished_run_says_so(reference, tmp_path, exp1_path, capsys):
    _, ref = reference
    assert cli.main(["run", "--resume", str(ref)]) == 0
    assert "nothing to resume" in capsys.readouterr().out
    out = tmp_path / "run"
    (out).mkdir()
    for f in ("summary.json", "events.jsonl", "scenario.toml"):
        (out / f).write_bytes((ref / f).read_bytes())
    s = json.loads((out / "summary.json").read_text())
    m = len(s["instantiations"])                   # a run interrupted before its first cycle ended
    s.update(status="interrupted", cycles=0, trials=[0] * m, successes=[0] * m, successful=[], winner=None,
             winner_alpha=None, converged=False, sim_time_s=0.0, probabilities=[1 / m] * m)
    (out / "summary.json").write_text(json.dumps(s))
    (out / "events.jsonl").write_text("")
    assert cli.main(["run", str(exp1_path), "--resume", str(out), "--set", "learner.beta=0.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not the one the run was started with" in err[0]


@pytest.mark.parametrize("backend", ["planar", pytest.param("dart", marks=pytest.mark.slow)])
def test_reset_is_complete(exp1_path, backend):
    """After reset(pose) a backend that has walked behaves as a new one (what resume needs)."""
    sc = load(exp1_path)
    a = assembly.cosimulation(sc, backend, None, Streams(1))
    b = assembly.cosimulation(sc, backend, None, Streams(1))
    a.walk(0.3, 3.0)
    checkpoint.restore(b.cpg, checkpoint.capture(a.cpg))
    for cs in (a, b):
        cs.place((0.2, 0.1, 0.5))
    pa, pb = [], []
    for _ in range(40):
        a.tick(0.2)
        b.tick(0.2)
        pa.append(a.backend.pose())
        pb.append(b.backend.pose())
    assert pa == pb
    assert np.hypot(*np.subtract(pa[-1][:2], (0.2, 0.1))) > 0.01      # it did walk


def test_checkpoint_round_trip_is_exact():
    class Thing:
        STATE = ("a", "b", "c", "d")

    t = Thing()
    t.a = np.array([[0.1, 1 / 3], [np.pi, -0.0]])
    t.b, t.c, t.d = 7, (1.5, "x"), {1: (0.25, 2.0)}
    s = checkpoint.loads(checkpoint.dumps(checkpoint.capture(t)))
    u = Thing()
    checkpoint.restore(u, s)
    assert u.a.tobytes() == t.a.tobytes() and u.a.dtype == t.a.dtype
    assert (u.b, u.c, u.d) == (t.b, t.c, t.d)
    st = Streams(5)
    g = st.generator("x")
    g.random(3)
    saved = json.loads(json.dumps(st.state()))
    want = g.random(4)
    st.restore(saved)
    assert np.array_equal(g.random(4), want)


@pytest.mark.slow
def test_dart_run_resumes_to_the_same_result(exp1_path, tmp_path, monkeypatch):
    sc = load(exp1_path, overrides=TINY + ["protocol.max_cycles=3"])
    ref, out = tmp_path / "ref", tmp_path / "run"
    Experiment(sc, backend="dart", seed=2).run(out=str(ref))
    real = Experiment.run_cycle

    def interrupt(self, cycle):
        if cycle == 2:
            raise KeyboardInterrupt
        return real(self, cycle)

    monkeypatch.setattr(Experiment, "run_cycle", interrupt)
    with pytest.raises(KeyboardInterrupt):
        Experiment(sc, backend="dart", seed=2).run(out=str(out))
    monkeypatch.setattr(Experiment, "run_cycle", real)
    resume(out)
    _same_run(ref, out)
