"""The CLI against hostile and clumsy input: exit 0, 1 or 2, never a traceback for bad
input (exit 2, one ``error:`` line naming it), and nothing written outside ``--out``."""

import contextlib
import io
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmb_lite import cli

from helpers import examples

ROOT = Path(__file__).resolve().parent.parent
EXP1 = (ROOT / "scenarios" / "paper_exp1.toml").read_text()
TINY = ["--set", "protocol.epochs=1", "--set", "protocol.leg_cycles_per_epoch=1",
        "--set", "protocol.t_max_s=0.5", "--set", "protocol.max_cycles=1"]


def _call(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv)
        except SystemExit as exc:            # argparse: exit 2 with its usage line
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


VALUES = st.sampled_from(["1e999", "-1", "0", '"../x"', '"/abs"', "[[[", "nan", "inf", "'a'", "true",
                          "{}", "", "1" * 5000, "[" * 3000 + "]" * 3000, '"\\u0000"', "0.5 junk",
                          "9223372036854775808", "[0.0, 0.0]", '"gaussian"', "1e-300"])


@st.composite
def scenario_text(draw):
    lines = EXP1.splitlines()
    for _ in range(draw(st.integers(0, 3))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["value", "delete", "duplicate", "truncate"]))
        if kind == "value" and "=" in lines[i]:
            lines[i] = lines[i].split("=", 1)[0] + "= " + draw(VALUES)
        elif kind == "delete":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "truncate":
            lines = lines[:i] + [lines[i][: draw(st.integers(0, len(lines[i])))]]
    return "\n".join(lines) + "\n"


KEYS = st.sampled_from(["scenario.name", "scenario.seed", "learner.beta", "protocol.epochs",
                        "world.chemicals[0].sigma", "world.chemicals[9].sigma", "reward.units",
                        "nope.key", "a..b", "", "protocol.start", "cpg.mu"])


@st.composite
def argv(draw, tmp: Path):
    command = draw(st.sampled_from(["run", "run", "validate", "plot", "walk", "compare", "plugins", "bogus"]))
    target = draw(st.sampled_from(["scen.toml", "scen.toml", "missing.toml", "adir", "afile/below.toml"]))
    args = [command]
    if command == "plot":
        args.append(str(tmp / draw(st.sampled_from(["out", "adir", "missing", "scen.toml"]))))
    elif command not in ("plugins",):
        args.append(str(tmp / target))
    if command in ("run", "walk", "compare") and draw(st.booleans()):
        args += ["--out", draw(st.sampled_from([str(tmp / "out"), "", str(tmp / "afile" / "x")]))]
    elif command in ("run", "walk", "compare"):
        args += ["--out", str(tmp / "out")]
    if command in ("run", "compare") and draw(st.booleans()):
        args += ["--seed", draw(st.sampled_from(["3", "-1", "9223372036854775808", "x", "1" * 5000]))]
    if command in ("run", "walk", "validate") and draw(st.booleans()):
        args += ["--backend", draw(st.sampled_from(["planar", "nope", ""]))]
    if command in ("walk", "compare"):
        args += ["--seconds", draw(st.sampled_from(["0.5", "inf", "nan", "-1", "1e9", "abc", "1e-9"]))]
    if command == "compare":
        args += ["--backends", "planar", "planar"]
    for _ in range(draw(st.integers(0, 2))):
        args += ["--set", draw(KEYS) + draw(st.sampled_from(["=", "", "=="])) + draw(VALUES)]
    if command in ("run", "validate", "walk", "compare"):
        args += TINY
    if command == "run":
        args.append("--quiet")
    return args


@examples(10, 60)                   # about 0.3 s an example
def test_cli_exit_codes_no_traceback_nothing_outside_out(examples):
    @settings(max_examples=examples, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(data=st.data())
    def case(data):
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d).resolve()
            (tmp / "scen.toml").write_text(data.draw(scenario_text()))
            (tmp / "adir").mkdir()
            (tmp / "afile").write_text("a file")
            before = _files(tmp)
            cwd = os.getcwd()
            os.chdir(tmp)                         # default run directories land in tmp/runs
            try:
                args = data.draw(argv(tmp))
                code, out, err = _call(args)
            finally:
                os.chdir(cwd)
            assert code in (0, 1, 2), (args, code, err)
            if code == 2:
                assert "Traceback" not in err, (args, err)
                lines = [line for line in err.splitlines() if line.strip()]
                assert lines and lines[-1].startswith(("error:", "mmb-lite")) or "error:" in err, (args, err)
            if code == 1:
                assert "Traceback" not in err or "SimulationError" in err, (args, err)   # no internal bug
            new = _files(tmp) - before
            outside = [p for p in new
                       if not (p == "out" or p.startswith("out/") or p == "runs" or p.startswith("runs/"))]
            assert not outside, (args, outside)

    case()


def _tiny_file(tmp_path, text=EXP1):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("override, says", [
    ('scenario.name="../../x"', "scenario.name: expected a name"),
    ('scenario.name="/abs/x"', "scenario.name: expected a name"),
    ("scenario.name=-x", "scenario.name: expected a name"),
    ('scenario.name="a\\u0000b"', "scenario.name"),
    ('scenario.name="' + "n" * 101 + '"', "at most 100 characters"),
    ("scenario.seed=9223372036854775808", "scenario.seed: expected an integer in 0 .. 2^63-1"),
    ("learner.beta=0.3 # note", "text follows it"),
    ("learner.beta=0.3 4", "learner.beta"),
    ("protocol.epochs=" + "1" * 5000, "not a usable value"),
    ("world.chemicals[0].sigma=1e-300", "world.chemicals[0]: the field reads nan"),
])
def test_bad_input_is_one_error_line_naming_it(tmp_path, override, says):
    code, _, err = _call(["run", str(ROOT / "scenarios" / "paper_exp1.toml"), "--out", str(tmp_path / "o"),
                          "--set", override, *TINY, "--quiet"])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:") and says in lines[0], err
    assert "--set" in lines[0] or "world.chemicals[0]" in lines[0]     # the override, or the key
    assert not (tmp_path / "o").exists()


def test_hostile_files_and_paths(tmp_path):
    run = lambda *a: _call(["run", *map(str, a), "--quiet", *TINY])   # noqa: E731
    os.mkfifo(tmp_path / "fifo")
    deep = _tiny_file(tmp_path, "a = " + "[" * 5000 + "]" * 5000 + "\n")
    big = tmp_path / "big.toml"
    big.write_text("[scenario]\nname = 'x'\nseed = " + "1" * 5000 + "\n")
    (tmp_path / "file").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    exp1 = ROOT / "scenarios" / "paper_exp1.toml"
    cases = [
        (run(tmp_path / "fifo"), "not a regular file"),
        (run(deep), "nested too deeply"),
        (run(big), "not a usable TOML file"),
        (run(exp1, "--out", tmp_path / "file" / "below"), "Not a directory"),
        (run(exp1, "--out", tmp_path / "dangling"), "is a symbolic link, not a folder"),
        (run(exp1, "--out", tmp_path / ("x" * 300)), "File name too long"),
        (run(exp1, "--out", ""), "--out: expected a directory path"),
        (run(exp1, "--seed", str(2**63)), "--seed: expected an integer in 0 .. 2^63-1"),
        (_call(["walk", str(exp1), "--seconds", "inf", "--out", str(tmp_path / "w")]), "--seconds"),
        (_call(["walk", str(exp1), "--seconds", "1e-9", "--out", str(tmp_path / "w")]), "--seconds"),
        (_call(["compare", str(exp1), "--seconds", "1e7", "--out", str(tmp_path / "c")]), "--seconds"),
        (_call(["plot", str(tmp_path)]), "not a run directory"),
    ]
    for (code, _, err), says in cases:
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("error:") and says in lines[0], (says, err)


def test_instantiations_are_counted_before_any_work(tmp_path):
    import re

    chems = "".join(f'[[world.chemicals]]\nname = "C{i}"\nfield = "constant"\nvalue = 0.5\n\n' for i in range(12))
    units = ", ".join(f'"C{i}", "1/C{i}"' for i in range(12))
    text = re.sub(r"\[\[world\.chemicals\]\].*?(?=\n\[(?!\[world))", chems, EXP1, flags=re.S)
    text = re.sub(r"\[reward\].*?(?=\n\[)", f"[reward]\nunits = [{units}]\n", text, flags=re.S)
    text = re.sub(r'inputs = \[.*?\]', 'inputs = ["C0"]', text)
    code, _, err = _call(["validate", str(_tiny_file(tmp_path, text))])
    assert code == 2 and "531440 instantiations" in err and "C11" in err and "1/C11" in err, err


@pytest.mark.parametrize("units", [["I1"], ["I1", "1/I1"], ["I1", "I2", "1/I1", "1/I2"], ["I1", "1/I1", "T"],
                                   ["A", "B", "1/C", "C", "1/D"]])
def test_instantiations_counted_equal_those_enumerated(units):
    from mmb_lite.learning.reward import count_instantiations, enumerate_instantiations

    assert count_instantiations(units) == len(enumerate_instantiations(units))


def test_a_non_finite_reading_during_the_run_names_the_chemical_and_time():
    import math

    from mmb_lite.errors import SimulationError
    from mmb_lite.experiment import Experiment
    from mmb_lite.scenario import load

    sc = load(ROOT / "scenarios" / "paper_exp1.toml", overrides=[a for a in TINY if a != "--set"])
    exp = Experiment(sc)
    d = exp.senses.detectors[0]
    field = d.field
    d.field = type("Holed", (), {"scale": field.scale,
                                 "__call__": lambda self, x, y: math.nan if abs(x) > 0.05 else field(x, y)})()
    with pytest.raises(SimulationError, match=r"non-finite reading of world\.chemicals\[0\] \(I1\) at .* at sim time"):
        exp.run()


def test_one_call_leaves_nothing_for_the_next(tmp_path):
    """main() parses with one parser per process: what a call was given (its --set, its
    --grid) is not what the next call, given none, gets."""
    scenario = tmp_path / "exp1.toml"
    scenario.write_text(EXP1)
    bad = _call(["validate", str(scenario), "--set", "protocol.epochs=0"])
    assert bad[0] == 2 and "protocol.epochs" in bad[2]
    assert _call(["validate", str(scenario)])[0] == 0
    dry = ["sweep", str(scenario), "--seeds", "1", "--out", str(tmp_path / "s"), "--dry-run"]
    assert _call(dry + ["--grid", "protocol.epochs=0,1"])[0] == 2
    assert _call(dry)[0] == 0
