"""The 3-D backend beyond the conformance suite: long walk, a reduced experiment."""

import importlib.util
import math
import subprocess
import sys

import pytest

from mmb_lite import cli
from mmb_lite.runlog import read_summary

if importlib.util.find_spec("dartpy") is None:    # the backend imports it when a test builds a robot
    pytest.skip("dartpy is not installed", allow_module_level=True)


@pytest.mark.parametrize("duration", [20.0, pytest.param(60.0, marks=pytest.mark.slow)])
def test_a_long_walk_is_finite_and_upright(duration):
    """Straight and turning in turns of 10 s: finite, upright, never on the ground, walking."""
    from mmb_lite.testing.conformance import make

    cs = make("dart")
    cs.place((0.0, 0.0, 0.0))
    worst, t, walked = 0.0, 0.0, 0.0
    last = cs.backend.pose()
    while t < duration:
        cs.walk(0.0 if (int(t) // 10) % 2 == 0 else 0.2, 0.5)
        t += 0.5
        st = cs.backend.state()
        walked += math.hypot(st["pose"][0] - last[0], st["pose"][1] - last[1])
        last = st["pose"]
        assert all(math.isfinite(v) for v in st["pose"])
        worst = max(worst, abs(st["roll"]), abs(st["pitch"]))
        assert st["height"] > 0.04, "the torso sank to the ground"
    assert math.degrees(worst) < 25.0
    assert walked > duration / 6.0                      # it really walked (about 0.25 m/s)


def test_reduced_paper_exp1_on_dart_completes(exp1_path, tmp_path):
    out = tmp_path / "dart"
    code = cli.main(["run", str(exp1_path), "--backend", "dart", "--out", str(out), "--quiet",
                     "--set", "protocol.epochs=2", "--set", "protocol.leg_cycles_per_epoch=2",
                     "--set", "protocol.t_max_s=5", "--set", "protocol.max_cycles=2"])
    assert code == 0
    s = read_summary(out)
    assert s["backend"] == "dart" and s["cycles"] == 2 and s["finished"]


def test_missing_dartpy_is_one_line_and_exit_2(exp1_path, tmp_path):
    code = ("import sys; sys.modules['dartpy'] = None; from mmb_lite import cli; "
            f"raise SystemExit(cli.main(['run', {str(exp1_path)!r}, '--backend', 'dart', '--quiet', "
            f"'--out', {str(tmp_path / 'x')!r}]))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip() == 'error: --backend dart: dartpy is not installed; install with pip install "mmb-lite[dart]"'
