"""The run directory contract (docs/run-directory.md): one run per directory, one run id
in every file, the lock, replacing an earlier run as a whole, and the one reader."""

import json
import os
import shutil
import socket

import numpy as np
import pytest

from mmb_lite import cli, plugins
from mmb_lite.runlog import RunDirError, RunWriter, read_run, strip_wall_times

from helpers import no_raster, run_cli

pytestmark = pytest.mark.xdist_group("rundir")     # one test process: its finished runs are made once

TINY = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=2", "protocol.t_max_s=3",
        "protocol.max_cycles=3"]


def _run(scenario, out, *extra):
    return run_cli(scenario, out, TINY, *extra)


def _err_lines(capsys):
    err = capsys.readouterr().err
    return [line for line in err.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    from helpers import SCENARIOS

    out = tmp_path_factory.mktemp("finished") / "run"
    assert _run(SCENARIOS / "paper_exp1.toml", out) == 0
    return out


def test_every_file_carries_the_run_id_and_the_reader_agrees(finished_run):
    out = finished_run
    rec = read_run(out)
    rid = rec.run_id
    assert rec.status == "finished" and len(rec.cycles) == 3 and [c.cycle for c in rec.cycles] == [1, 2, 3]
    assert (out / "scenario.toml").read_text().splitlines()[0] == f"# mmb-lite run {rid}"
    assert all(e["run_id"] == rid for e in rec.event_records())
    assert json.loads((out / "summary.json").read_text())["run_id"] == rid
    with np.load(out / "arrays.npz") as z:
        assert str(z["run_id"]) == rid
        assert z["k"].tolist() == [c.k for c in rec.cycles]            # k 1-based in the record and on disk
    assert all(c.path is not None and len(c.path) > 1 for c in rec.cycles)
    assert not (out / "cycles").exists()              # merged into arrays.npz at the end
    assert int(rec.arrays["path_lengths"].sum()) == len(rec.arrays["paths"])


def test_saved_scenario_is_the_run_that_was_done(exp1_path, tmp_path):
    # a second backend name (the planar class under another entry point), so that
    # --backend really changes what the file says
    with plugins.registered("backends", "planar_alias", "mmb_lite.backends.planar:PlanarBackend"):
        a, b = tmp_path / "a", tmp_path / "b"
        assert _run(exp1_path, a, "--seed", "7", "--backend", "planar_alias", "--set", "learner.beta=0.4") == 0
        text = (a / "scenario.toml").read_text()
        assert "seed = 7" in text and 'backend = "planar_alias"' in text and "beta = 0.4" in text
        assert cli.main(["run", str(a / "scenario.toml"), "--out", str(b), "--quiet"]) == 0
        ra, rb = read_run(a), read_run(b)
        assert strip_wall_times(ra.event_records()) == strip_wall_times(rb.event_records())
        assert rb.seed == 7 and rb.backend == "planar_alias"


def test_a_live_directory_is_refused_naming_its_holder(exp1_path, tmp_path, capsys):
    out = tmp_path / "run"
    holder = RunWriter.create(out, "x = 1\n")        # holds the lock, as a live run does
    try:
        assert _run(exp1_path, out) == 2
        lines = _err_lines(capsys)
        assert len(lines) == 1 and lines[0].startswith("error:")
        assert f"process {os.getpid()} on host {socket.gethostname()}" in lines[0]
        assert (out / "scenario.toml").read_text().endswith("x = 1\n")   # nothing of it touched
    finally:
        holder.close({"status": "interrupted", "cycles": 0})


def test_a_killed_holders_lock_is_taken_over(exp1_path, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / ".lock").write_text(json.dumps({"pid": 2**22 + 12345, "host": socket.gethostname(),
                                           "run_id": "old"}))
    assert _run(exp1_path, out) == 0
    assert "which is gone" in capsys.readouterr().err
    assert read_run(out).status == "finished"


def test_an_earlier_run_is_replaced_as_a_whole(exp1_path, tmp_path):
    out = tmp_path / "run"
    with no_raster():                   # figure files, not pixels, are what is replaced
        assert _run(exp1_path, out, "--plots") == 0
    old = read_run(out)
    assert (out / "probabilities.png").is_file()
    (out / "cycles").mkdir()
    (out / "cycles" / "000009.npz").write_bytes(b"left by a kill")
    assert _run(exp1_path, out, "--seed", "2", "--set", "protocol.max_cycles=2") == 0
    new = read_run(out)
    assert new.run_id != old.run_id and len(new.cycles) == 2
    assert not (out / "probabilities.png").exists()      # figures of the old run went with it
    assert not (out / "cycles").exists()


@pytest.fixture(scope="module")
def plotted_run(tmp_path_factory):
    from helpers import SCENARIOS

    out = tmp_path_factory.mktemp("plotted") / "run"
    with no_raster():                   # figure files, not pixels, are what must be kept
        assert _run(SCENARIOS / "paper_exp1.toml", out, "--plots") == 0
    return out


@pytest.mark.parametrize("name", ["probabilities.png", "paper.pdf", "talk.gif", "draft.tmp", "cycles"])
def test_a_file_mmb_lite_did_not_write_is_never_deleted(plotted_run, exp1_path, tmp_path, capsys, name):
    """A run's own figure that the user has changed, or any file beside a run, is the user's:
    the run there is not replaced and every file stays as it was."""
    out = tmp_path / "run"
    shutil.copytree(plotted_run, out)
    if name == "cycles":
        (out / "cycles").mkdir()
        (out / "cycles" / "notes.txt").write_text("mine")
    else:
        (out / name).write_bytes(b"the user's own file")
    capsys.readouterr()
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert _run(exp1_path, out, "--seed", "2") == 2
    lines = _err_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("error:") and "left alone" in lines[0], lines
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_a_directory_with_other_files_is_refused_and_left_alone(exp1_path, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    assert _run(exp1_path, out) == 2
    lines = _err_lines(capsys)
    assert len(lines) == 1 and "thesis.tex: is not a file of a run mmb-lite wrote" in lines[0], lines
    assert sorted(p.name for p in out.iterdir()) == ["thesis.tex"]          # not even a lock file
    assert (out / "thesis.tex").read_text() == "years of work"


@pytest.mark.parametrize("damage, says", [
    ("event_run_id", "belongs to another run"),
    ("scenario_run_id", "scenario.toml belongs to another run"),
    ("summary_garbage", "summary.json does not parse"),
    ("events_truncated", "complete lines"),
    ("arrays_garbage", "arrays.npz is damaged"),
])
def test_plot_refuses_a_mixed_or_corrupt_directory(finished_run, tmp_path, capsys, damage, says):
    out = tmp_path / "run"
    shutil.copytree(finished_run, out)
    if damage == "event_run_id":
        lines = (out / "events.jsonl").read_text().splitlines()
        e = json.loads(lines[1])
        e["run_id"] = "someone-else"
        lines[1] = json.dumps(e)
        (out / "events.jsonl").write_text("\n".join(lines) + "\n")
    elif damage == "scenario_run_id":
        text = (out / "scenario.toml").read_text().split("\n", 1)[1]
        (out / "scenario.toml").write_text("# mmb-lite run other\n" + text)
    elif damage == "summary_garbage":
        (out / "summary.json").write_text('{"status": "fini')
    elif damage == "events_truncated":
        (out / "events.jsonl").write_text((out / "events.jsonl").read_text().splitlines()[0] + "\n")
    elif damage == "arrays_garbage":
        (out / "arrays.npz").write_bytes(b"PK\x03\x04 not a zip")
    assert cli.main(["plot", str(out)]) == 2
    lines = _err_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("error:") and says in lines[0], lines


def test_files_follow_the_umask(exp1_path, tmp_path):
    old = os.umask(0o027)
    try:
        out = tmp_path / "run"
        assert _run(exp1_path, out) == 0
    finally:
        os.umask(old)
    for name in ("summary.json", "events.jsonl", "scenario.toml", "arrays.npz"):
        assert (out / name).stat().st_mode & 0o777 == 0o640, name


def test_a_directory_without_a_run_id_is_not_a_run(tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"finished": True, "cycles": 1, "instantiations": [[1]]}))
    (out / "events.jsonl").write_text(json.dumps({"cycle": 1, "k": 1}) + "\n")
    (out / "scenario.toml").write_text("[scenario]\nname = 'x'\n")
    with pytest.raises(RunDirError, match="no valid status and run_id"):
        read_run(out)
