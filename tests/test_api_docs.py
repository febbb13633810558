"""docs/api.md is what the package does: its Python examples run, in order, in one session,
in a fresh folder; every name `mmb_lite` exports has a line there; the strictness it
states is pyproject.toml's [tool.mypy]; the package ships its type hints."""

import os
import re
import shutil
import tomllib

import pytest

from helpers import ROOT

DOC = ROOT / "docs" / "api.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


@pytest.mark.xdist_group("api_docs")
def test_every_example_of_docs_api_runs(tmp_path, monkeypatch):
    shutil.copytree(ROOT / "scenarios", tmp_path / "scenarios")
    shutil.copytree(ROOT / "studies", tmp_path / "studies")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    blocks = _blocks()
    assert len(blocks) >= 6
    for i, code in enumerate(blocks):
        try:
            exec(compile(code, f"docs/api.md, python block {i + 1}", "exec"), namespace)
        except Exception as exc:                     # the block's number in the failure
            raise AssertionError(f"docs/api.md, python block {i + 1}: {type(exc).__name__}: {exc}") from exc
    assert (tmp_path / "runs" / "exp1-s1" / "summary.json").is_file()
    assert (tmp_path / "studies-out" / "exp1" / "results.csv").is_file()


def test_every_exported_name_has_a_line_in_the_last_block():
    import mmb_lite

    last = [b for b in _blocks() if "import mmb_lite" in b][-1]
    for name in mmb_lite.__all__:
        assert re.search(rf"mmb_lite\.{re.escape(name)}\b", last), f"docs/api.md has no one-line example of {name}"
        getattr(mmb_lite, name)                      # and each is there


def test_the_strictness_docs_api_states_is_pyprojects():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    mypy = cfg["tool"]["mypy"]
    text = DOC.read_text()
    for flag in ("check_untyped_defs", "strict_equality", "warn_unused_ignores", "warn_redundant_casts", "extra_checks"):
        assert mypy.get(flag) is True and f"`{flag}`" in text, flag
    strict = [o for o in mypy["overrides"] if o.get("disallow_untyped_defs")]
    assert len(strict) == 1 and strict[0]["disallow_incomplete_defs"] is True
    for module in strict[0]["module"]:
        name = module.removesuffix(".*")
        assert name == "mmb_lite" or f"`{name}`" in text, f"docs/api.md does not name {name} among the strict modules"
    ignored = next(o for o in mypy["overrides"] if o.get("ignore_missing_imports"))["module"]
    assert {m.split(".")[0] for m in ignored} == {"dartpy", "scipy", "lifelines", "tqdm", "imageio_ffmpeg", "jupytext"}
    assert "python -m mypy" in (ROOT / ".ci" / "run").read_text()


def test_the_package_ships_py_typed():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "py.typed" in cfg["tool"]["setuptools"]["package-data"]["mmb_lite"]
    assert (ROOT / "mmb_lite" / "py.typed").is_file() and os.path.getsize(ROOT / "mmb_lite" / "py.typed") == 0


@pytest.mark.slow
def test_a_script_type_checks_against_the_installed_wheel(tmp_path):
    """What a user's type checker sees: the wheel installed into a new environment (no
    dependencies: they are Any there), and this page's examples checked against it."""
    import subprocess
    import sys

    def run(*cmd):
        return subprocess.run(cmd, capture_output=True, text=True, timeout=600)

    built = run(sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "--no-build-isolation", "-q",
                "-w", str(tmp_path / "wheel"))
    assert built.returncode == 0, built.stderr
    wheel = next((tmp_path / "wheel").glob("mmb_lite-*.whl"))
    venv = tmp_path / "venv"
    assert run(sys.executable, "-m", "venv", str(venv)).returncode == 0
    python = venv / "bin" / "python"
    assert run(str(python), "-m", "pip", "install", "-q", "--no-deps", str(wheel)).returncode == 0
    script = tmp_path / "script.py"
    script.write_text("\n".join(_blocks()) + "\nreveal_type(run)\nreveal_type(run.cycles)\nreveal_type(done)\n"
                      "reveal_type(ev)\nreveal_type(summary)\n")
    checked = run(sys.executable, "-m", "mypy", "--python-executable", str(python), "--follow-imports=silent",
                  "--check-untyped-defs", "--no-incremental", str(script))
    assert checked.returncode == 0, checked.stdout
    for want in ('"mmb_lite.record.Run"', '"tuple[mmb_lite.record.Cycle, ...]"', '"mmb_lite.study.sweep.SweepOutcome"',
                 '"mmb_lite.evaluation.Evaluation"', '"dict[str, Any]"'):
        assert want in checked.stdout, (want, checked.stdout)
