"""mmb-lite animate: one frame per cycle plus the final one, from a finished run and from
a run directory without arrays.npz; .mp4 without ffmpeg is one error line."""

import json
import os

import pytest
from PIL import Image

from mmb_lite import Experiment, load
from mmb_lite.cli import main
from mmb_lite.viz import animate


@pytest.fixture(scope="module")
def rundir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    sc = load("scenarios/paper_exp1.toml", overrides=["protocol.epochs=5", "protocol.max_cycles=3"])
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


def test_animate_without_arrays_still_animates_the_automaton(rundir, tmp_path):
    cut = tmp_path / "cut"
    cut.mkdir()
    for name in ("scenario.toml", "summary.json"):
        (cut / name).write_bytes((rundir / name).read_bytes())
    lines = (rundir / "events.jsonl").read_text().splitlines()[:2]      # as if killed after cycle 2
    (cut / "events.jsonl").write_text("\n".join(lines) + "\n")
    run = animate.read_run(cut)
    assert run.paths is None and len(run.events) == 2
    assert frames_of(animate.write(cut)) == 3


def test_mp4_without_ffmpeg_is_one_error_line(rundir, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["animate", str(rundir), "--out", str(tmp_path / "a.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out") and "ffmpeg" in err and err.count("\n") == 1
    assert not (tmp_path / "a.mp4").exists()


def test_bad_input_exits_2(tmp_path, rundir, capsys):
    assert main(["animate", str(tmp_path)]) == 2
    assert main(["animate", str(rundir), "--fps", "0"]) == 2
    assert main(["animate", str(rundir), "--out", str(tmp_path / "a.png")]) == 2
    assert all(line.startswith("error: ") for line in capsys.readouterr().err.splitlines())
