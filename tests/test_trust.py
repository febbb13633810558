"""What mmb-lite never does (docs/run-directory.md): follow a link when writing, delete or
overwrite a file it did not write, read an unbounded file, continue another run than the
one that was started, or let two writers share a study folder."""

import io
import json
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from mmb_lite import cli
from mmb_lite.files import FileError, Folder, json_depth, load_npz, write_output
from mmb_lite.runlog import RunDirError, read_run

from helpers import no_raster

pytestmark = pytest.mark.xdist_group("trust")     # one test process: its finished run and study are made once

ROOT = Path(__file__).resolve().parent.parent
EXP1 = ROOT / "scenarios" / "paper_exp1.toml"
TINY = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=1", "protocol.t_max_s=2", "protocol.max_cycles=2"]


def run(*args: str) -> int:
    return cli.main(list(args))


def run_tiny(out: Path, *extra: str) -> int:
    sets = [a for s in TINY for a in ("--set", s)]
    return run("run", str(EXP1), "--out", str(out), "--quiet", *sets, *extra)


def one_error(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("error:"), err
    return err[0]


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("trust") / "run"
    with no_raster():                   # its figures are files to protect, not pictures to look at
        assert run_tiny(out, "--plots") == 0
    return out


@pytest.fixture
def canary(tmp_path) -> Path:
    c = tmp_path / "canary" / "secret.txt"
    c.parent.mkdir()
    c.write_bytes(b"not mmb-lite's")
    return c


def _same(canary: Path, st: os.stat_result) -> bool:
    now = canary.stat()
    return canary.read_bytes() == b"not mmb-lite's" and (now.st_ino, now.st_mtime_ns) == (st.st_ino, st.st_mtime_ns)


# --------------------------------------------------------------------------- links

@pytest.mark.parametrize("where", ["summary.json", "scenario.toml", "events.jsonl", "arrays.npz", ".lock"])
def test_a_symlink_is_never_followed_when_writing(finished, tmp_path, canary, capsys, where):
    """A link where a file of the run belongs: replacing the run there is refused, the
    link's target is untouched."""
    out = tmp_path / "run"
    shutil.copytree(finished, out, symlinks=True)
    (out / where).unlink()
    (out / where).symlink_to(canary)
    st = canary.stat()
    assert run_tiny(out, "--seed", "2") == 2
    assert "symbolic link" in one_error(capsys)
    assert _same(canary, st) and (out / where).is_symlink()


def test_resume_never_follows_a_linked_cycles_folder(tmp_path, canary, capsys):
    out = tmp_path / "run"
    assert run_tiny(out, "--set", "protocol.max_cycles=3") == 0
    summary = json.loads((out / "summary.json").read_text())
    # make it look killed after cycle 1, with its cycles/ replaced by a link to the canary's folder
    (out / "cycles").mkdir()
    (out / "cycles" / "000001.npz").write_bytes(b"")
    shutil.rmtree(out / "cycles")
    (out / "cycles").symlink_to(canary.parent, target_is_directory=True)
    summary.update(status="running", cycles=1)
    (out / "summary.json").write_text(json.dumps(summary))
    st = canary.stat()
    assert run("run", "--resume", str(out), "--quiet") == 2
    one_error(capsys)
    assert _same(canary, st) and sorted(os.listdir(canary.parent)) == ["secret.txt"]


def test_the_run_folder_itself_is_not_reached_through_a_link(tmp_path, canary, capsys):
    link = tmp_path / "link"
    link.symlink_to(canary.parent, target_is_directory=True)
    st = canary.stat()
    assert run_tiny(link) == 2
    assert "symbolic link" in one_error(capsys)
    assert _same(canary, st) and sorted(os.listdir(canary.parent)) == ["secret.txt"]


def test_merge_never_copies_what_a_link_in_the_source_points_at(finished, tmp_path, canary):
    """A figure in a source run that is a link to any readable file is not copied."""
    from mmb_lite.runlog import copy_run

    src = tmp_path / "src"
    shutil.copytree(finished, src, symlinks=True)
    (src / "probabilities.png").unlink()
    (src / "probabilities.png").symlink_to(canary)
    dst = tmp_path / "dst"
    assert copy_run(src, dst) is True
    assert not (dst / "probabilities.png").exists()
    assert (dst / "trajectories.png").read_bytes() == (src / "trajectories.png").read_bytes()
    assert not any(b"not mmb-lite's" in p.read_bytes() for p in dst.iterdir() if p.is_file())


# --------------------------------------------------------------------------- deleting

def test_a_folder_of_user_files_is_never_cleaned(tmp_path, capsys):
    out = tmp_path / "thesis"
    out.mkdir()
    names = ["paper.pdf", "fig1.png", "talk.gif", "logo.svg", "defense.mp4", "draft.tmp"]
    for n in names:
        (out / n).write_bytes(n.encode())
    assert run_tiny(out) == 2
    assert "is not a file of a run mmb-lite wrote" in one_error(capsys)
    assert sorted(os.listdir(out)) == sorted(names)
    assert all((out / n).read_bytes() == n.encode() for n in names)


def test_an_output_is_never_written_over_a_file_mmb_lite_did_not_write(tmp_path):
    target = tmp_path / "fig.png"
    target.write_bytes(b"mine")
    with pytest.raises(FileError, match="left alone"):
        write_output(target, b"a figure", "a figure")
    assert target.read_bytes() == b"mine"
    other = tmp_path / "new.png"
    write_output(other, b"one", "a figure")
    write_output(other, b"two", "a figure")                    # ours, unchanged since: replaced
    assert other.read_bytes() == b"two"
    other.write_bytes(b"edited by the user")
    with pytest.raises(FileError, match="changed since"):
        write_output(other, b"three", "a figure")
    assert other.read_bytes() == b"edited by the user"


def test_a_study_goes_only_into_a_new_empty_or_own_folder(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "results.csv").write_text("my,own\n1,2\n")
    args = ["sweep", str(EXP1), "--seeds", "1", "--quiet", "--jobs", "1"] + [a for s in TINY for a in ("--set", s)]
    assert run(*args, "--out", str(out)) == 2
    assert "results.csv: is not a file of a study" in one_error(capsys)
    assert sorted(os.listdir(out)) == ["results.csv"] and (out / "results.csv").read_text() == "my,own\n1,2\n"
    assert run(*args, "--out", "") == 2
    assert "--out" in one_error(capsys)


def test_a_second_sweep_on_a_study_folder_is_refused(tmp_path, capsys):
    from mmb_lite.files import Folder as F

    out = tmp_path / "study"
    out.mkdir()
    with F.open(out) as f, f.lock({"doing": "sweep of the study paper_exp1"}, "--out"):
        args = ["sweep", str(EXP1), "--seeds", "1", "--quiet", "--jobs", "1", "--out", str(out)]
        assert run(*args, *[a for s in TINY for a in ("--set", s)]) == 2
        line = one_error(capsys)
    assert f"process {os.getpid()}" in line and "sweep of the study" in line
    assert sorted(os.listdir(out)) == [".lock"]


# --------------------------------------------------------------------------- reading

def test_an_npz_bomb_is_refused_before_it_is_inflated():
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("paths.npy", b"\0" * (8 * 2**20))         # 8 MiB of zeros (8 times the limit), about 8 KiB on disk
    data = buf.getvalue()
    assert len(data) < 2**20
    with pytest.raises(FileError, match="would inflate"):
        load_npz(data, "bomb.npz", max_member=2**20)
    good = io.BytesIO()
    np.savez(good, k=np.arange(3))
    assert load_npz(good.getvalue(), "good.npz")["k"].tolist() == [0, 1, 2]


def test_deep_json_is_refused_before_it_is_parsed(finished, tmp_path, capsys):
    assert json_depth('{"a": [1, {"b": "[[[["}]}') == 3            # brackets in strings do not count
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    (out / "summary.json").write_text("[" * 100_000 + "]" * 100_000)
    assert run("plot", str(out)) == 2
    assert "nested deeper" in one_error(capsys)


def _reference_depth(value) -> int:
    """The nesting depth of a parsed JSON value: what json_depth counts from the text."""
    if isinstance(value, list):
        return 1 + max(map(_reference_depth, value), default=0)
    if isinstance(value, dict):
        return 1 + max(map(_reference_depth, value.values()), default=0)
    return 0


def test_json_depth_counts_what_the_parser_nests_whatever_the_strings_hold():
    rng = np.random.default_rng(7)
    atoms = ["x", 'a\\"[{', "\\", "]}", '\\\\"', "é[", None, 1, 2.5, "\\u005b"]

    def value(d=0):
        r = rng.random()
        if d > 5 or r < 0.3:
            return atoms[rng.integers(len(atoms))]
        if r < 0.65:
            return [value(d + 1) for _ in range(rng.integers(0, 4))]
        return {atoms[rng.integers(4)] + str(i): value(d + 1) for i in range(rng.integers(0, 4))}

    for _ in range(500):
        v = value()
        for text in (json.dumps(v), json.dumps(v, ensure_ascii=False), json.dumps(v, indent=1)):
            assert json_depth(text) == json_depth(text.encode()) == _reference_depth(json.loads(text)), text


def test_a_summary_that_is_one_unterminated_string_is_one_error(finished, tmp_path, capsys):
    """200 KB of escaped quotes with no closing one (a text on which a backtracking string
    pattern takes time growing with the square of its length): one error naming the file."""
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    (out / "summary.json").write_bytes(b'"' + b'\\"' * 100_000)
    assert json_depth((out / "summary.json").read_bytes()) == 0
    assert run("plot", str(out)) == 2
    assert "summary.json" in one_error(capsys)


@pytest.mark.parametrize("edit, says", [
    ("success", "the critic's verdict of cycle 1"),
    ("sim_time", "the simulated time of cycle 1"),
    ("start", "the start of cycle 2"),
])
def test_arrays_that_contradict_the_events_are_refused(finished, tmp_path, capsys, edit, says):
    """arrays.npz rewritten to say every evaluation passed, or that the cycles took longer, or
    started elsewhere, than events.jsonl and the summary say: not drawn, one error."""
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    arrays = dict(np.load(out / "arrays.npz"))
    if edit == "success":
        arrays["success"] = ~arrays["success"]
    elif edit == "sim_time":
        arrays["sim_time"] = arrays["sim_time"] * 100
    else:
        arrays["start"][1, 0] += 0.01
    with open(out / "arrays.npz", "wb") as fh:
        np.savez(fh, **arrays)
    assert run("plot", str(out)) == 2
    assert f"disagree on {says}" in one_error(capsys)


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory) -> Path:
    """A run interrupted in its third cycle: status interrupted, two cycle files."""
    from mmb_lite import Experiment, load

    out = tmp_path_factory.mktemp("interrupted") / "run"
    real = Experiment.run_cycle

    def interrupt(self, cycle):
        if cycle == 3:
            raise KeyboardInterrupt
        return real(self, cycle)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Experiment, "run_cycle", interrupt)
        with pytest.raises(KeyboardInterrupt):
            Experiment(load(EXP1, overrides=TINY[:-1] + ["protocol.max_cycles=4"]), seed=1).run(out=str(out))
    assert sorted(p.name for p in (out / "cycles").iterdir()) == ["000001.npz", "000002.npz"]
    return out


@pytest.mark.parametrize("edit", ["reshaped", "removed"])
def test_cycle_files_of_two_motor_maps_are_one_error_naming_the_file(interrupted, tmp_path, capsys, edit):
    out = tmp_path / "run"
    shutil.copytree(interrupted, out)
    path = out / "cycles" / "000002.npz"
    arrays = dict(np.load(path))
    if edit == "reshaped":
        arrays.update(input_weights=np.zeros((5, 2)), output_weights=np.zeros(5), amplitudes=np.ones(5))
    else:
        for key in ("input_weights", "output_weights", "amplitudes"):
            arrays.pop(key)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    for command in (["plot", str(out)], ["run", "--resume", str(out), "--quiet"]):
        assert run(*command) == 2, command
        assert "cycles/000002.npz: its Motor Map" in one_error(capsys)
    assert path.stat().st_size > 0 and (out / "cycles" / "000001.npz").is_file()     # nothing deleted


def test_a_fifo_is_never_waited_on(finished, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    (out / "events.jsonl").unlink()
    os.mkfifo(out / "events.jsonl")
    with pytest.raises(RunDirError, match="special file"):
        read_run(out)
    with Folder.open(out) as f:
        with pytest.raises(FileError, match="special file"):
            f.read("events.jsonl")


def test_a_summary_field_that_is_not_what_a_run_writes_is_refused(finished, tmp_path):
    for key, value in [("probabilities", "0.5"), ("winner", 99), ("cycles", -1), ("sim_time_s", float("nan")),
                       ("instantiations", [[2, 0]])]:
        out = tmp_path / key
        shutil.copytree(finished, out)
        s = json.loads((out / "summary.json").read_text())
        s[key] = value
        (out / "summary.json").write_text(json.dumps(s))
        with pytest.raises(RunDirError):
            read_run(out)


# --------------------------------------------------------------------------- resuming

def test_resume_refuses_an_edited_scenario(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_tiny(out, "--set", "protocol.max_cycles=3") == 0
    s = json.loads((out / "summary.json").read_text())
    s.update(status="interrupted")
    (out / "summary.json").write_text(json.dumps(s))
    text = (out / "scenario.toml").read_text()
    (out / "scenario.toml").write_text(text.replace("max_cycles = 3", "max_cycles = 30"))
    assert run("run", "--resume", str(out), "--quiet") == 2
    assert "not the scenario the run was started with" in one_error(capsys)
    assert (out / "scenario.toml").read_text().count("max_cycles = 30") == 1


# --------------------------------------------------------------------------- found by a red-team pass

@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("trust-study") / "s"
    args = ["sweep", str(EXP1), "--seeds", "1-2", "--quiet", "--jobs", "1", "--out", str(out)]
    assert run(*args, *[a for s in TINY for a in ("--set", s)]) == 0
    return out


@pytest.mark.parametrize("target", ["results.csv", "study.json"])
def test_a_report_never_replaces_a_study_table(study, tmp_path, capsys, target):
    """The manifest records what kind of output a file is: a report never replaces a table."""
    s = tmp_path / "s"
    shutil.copytree(study, s)
    before = (s / target).read_bytes()
    assert run("report", str(s), "--out", str(s / target)) == 2
    assert "is not a report mmb-lite wrote" in one_error(capsys)
    assert (s / target).read_bytes() == before


def test_a_results_table_counts_each_cell_once(study, tmp_path, capsys):
    s = tmp_path / "s"
    shutil.copytree(study, s)
    lines = (s / "results.csv").read_text().splitlines()
    (s / "results.csv").write_text("\n".join([lines[0], lines[1], lines[1], lines[2]]) + "\n")
    assert run("report", str(s)) == 2
    assert "already on line 2" in one_error(capsys)


def test_a_forged_manifest_cannot_get_a_user_file_deleted(finished, tmp_path, capsys):
    """Only the figures a run draws under their own names are ever deleted, whatever the
    manifest claims."""
    import hashlib

    out = tmp_path / "run"
    shutil.copytree(finished, out)
    (out / "paper.pdf").write_bytes(b"thesis")
    manifest = json.loads((out / ".mmb-lite-written").read_text())
    manifest["paper.pdf"] = {"sha256": hashlib.sha256(b"thesis").hexdigest(), "what": "a figure"}
    (out / ".mmb-lite-written").write_text(json.dumps(manifest))
    assert run_tiny(out, "--seed", "2") == 2
    assert "paper.pdf: is not a file of a run mmb-lite wrote" in one_error(capsys)
    assert (out / "paper.pdf").read_bytes() == b"thesis"


@pytest.mark.parametrize("edit", [("winner", 3), ("seed", 7), ("trials", "bump"), ("successful", [1])])
def test_a_summary_that_disagrees_with_its_events_or_scenario_is_refused(finished, tmp_path, edit):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    s = json.loads((out / "summary.json").read_text())
    key, value = edit
    if value == "bump":
        s[key][0] += 1
    else:
        assert s[key] != value                      # the tiny run did not converge, succeed or use seed 7
        s[key] = value
    (out / "summary.json").write_text(json.dumps(s))
    with pytest.raises(RunDirError):
        read_run(out)


@pytest.mark.parametrize("argv", [["run", str(EXP1), "--seed", "1e3"], ["animate", "r", "--fps", "abc"], ["frob"]])
def test_a_bad_flag_is_one_error_line(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        run(*argv)
    assert exc.value.code == 2
    one_error(capsys)


@pytest.mark.parametrize("content", ["[1]", '{"address": 5}', "null", '{"address": "' + "x" * 2**21 + '"}'])
def test_a_malformed_scheduler_file_is_one_error_line(tmp_path, capsys, content):
    pytest.importorskip("distributed")
    f = tmp_path / "scheduler.json"
    f.write_text(content)
    args = ["sweep", str(EXP1), "--seeds", "1", "--quiet", "--out", str(tmp_path / "s"), "--scheduler", str(f)]
    assert run(*args, *[a for s in TINY for a in ("--set", s)]) == 2
    assert "is not a Dask scheduler file" in one_error(capsys)
    assert not (tmp_path / "s").exists()


def test_a_file_system_that_cannot_lock_is_not_called_in_use(tmp_path, capsys, monkeypatch):
    """flock failing with ENOLCK (an NFS mount without a lock daemon) is said as such."""
    import errno
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, os.strerror(errno.ENOLCK))
    monkeypatch.setattr(fcntl, "flock", no_locks)
    assert run_tiny(tmp_path / "run") == 2
    line = one_error(capsys)
    assert "cannot lock files" in line and "in use" not in line


@pytest.mark.parametrize("argv", [["validate", str(EXP1), "--set", "learner.beta\n=0.3"],
                                  ["sweep", str(EXP1), "--grid", "learner.beta\t=0.3", "--out", "x", "--dry-run"]])
def test_a_key_with_a_control_character_is_refused_not_stripped(argv, capsys):
    assert run(*argv) == 2
    line = one_error(capsys)
    assert "learner.beta\\n" in line or "learner.beta\\t" in line      # named, escaped, one line
