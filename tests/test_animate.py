"""mmb-lite animate: one frame per cycle plus the final one, from a finished run, an
interrupted run and a run directory without recorded paths; .mp4 without ffmpeg is one
error line."""

import json

import pytest
from PIL import Image

from mmb_lite import Experiment, load, read_run
from mmb_lite.cli import main
from mmb_lite.viz import animate

pytestmark = pytest.mark.xdist_group("animate")     # one test process: the run it animates is made once


@pytest.fixture(scope="module")
def rundir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    sc = load("scenarios/paper_exp1.toml", overrides=["protocol.epochs=5", "protocol.max_cycles=3", "protocol.t_max_s=8"])
    Experiment(sc, seed=1).run(out=str(out))
    return out


def frames_of(path):
    with Image.open(path) as im:
        return im.n_frames


def test_animate_writes_one_frame_per_cycle_and_a_final_one(rundir, tmp_path, capsys):
    cycles = len((rundir / "events.jsonl").read_text().splitlines())
    assert main(["animate", str(rundir), "--out", str(tmp_path / "a.gif"), "--fps", "4"]) == 0
    assert frames_of(tmp_path / "a.gif") == cycles + 1
    with Image.open(tmp_path / "a.gif") as im:
        assert im.info["duration"] == 250


def test_an_interrupted_run_is_animated_up_to_its_last_complete_cycle(tmp_path, monkeypatch):
    out = tmp_path / "cut"
    sc = load("scenarios/paper_exp1.toml", overrides=["protocol.epochs=2", "protocol.max_cycles=5", "protocol.t_max_s=5"])
    exp = Experiment(sc, seed=1)
    run_cycle = exp.run_cycle

    def interrupted_in_cycle_3(cycle):
        if cycle == 3:
            raise KeyboardInterrupt
        return run_cycle(cycle)

    monkeypatch.setattr(exp, "run_cycle", interrupted_in_cycle_3)
    with pytest.raises(KeyboardInterrupt):
        exp.run(out=str(out))
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    run = read_run(out)
    assert run.status == "interrupted" and len(run.cycles) == 2
    assert len(run.paths) == 2 and all(len(p) > 1 for p in run.paths)
    assert frames_of(animate.write(out)) == 3


def test_mp4_decodes_with_one_frame_per_cycle_plus_the_title(rundir, tmp_path):
    """The [course] extra brings an ffmpeg (imageio-ffmpeg) when none is on PATH."""
    import imageio_ffmpeg

    out = animate.write(rundir, tmp_path / "a.mp4", fps=4)
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
    n = len(read_run(rundir).cycles)
    assert frames == n + 1               # as the GIF's (test_animate_writes_one_frame_per_cycle_and_a_final_one)
    assert seconds == pytest.approx((n + 1) / 4, abs=0.3)


def test_mp4_without_ffmpeg_is_one_error_line(rundir, tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)        # the extra not installed
    assert main(["animate", str(rundir), "--out", str(tmp_path / "a.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out") and "ffmpeg" in err and err.count("\n") == 1
    assert not (tmp_path / "a.mp4").exists()


def test_bad_input_exits_2(tmp_path, rundir, capsys):
    assert main(["animate", str(tmp_path)]) == 2
    assert main(["animate", str(rundir), "--fps", "0"]) == 2
    assert main(["animate", str(rundir), "--out", str(tmp_path / "a.png")]) == 2
    assert all(line.startswith("error: ") for line in capsys.readouterr().err.splitlines())
