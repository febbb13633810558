"""The documentation cannot drift from the code."""

import re

from mmb_lite.reference import MARKER, reference_markdown

from conftest import ROOT


def test_scenario_reference_is_generated_from_the_declarations():
    text = (ROOT / "docs" / "scenarios.md").read_text()
    assert MARKER in text
    assert text.split(MARKER, 1)[1] == reference_markdown(), \
        "docs/scenarios.md is stale: regenerate it with python -m mmb_lite.reference"


def test_readme_first_screen_has_exactly_two_setup_commands():
    readme = (ROOT / "README.md").read_text()
    first = readme.split("## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", first, flags=re.S)
    commands = [line for b in blocks for line in b.splitlines() if line and not line.startswith("#")]
    assert len(commands) == 2
    assert "mmb-lite run scenarios/paper_exp1.toml --plots" in commands[0]
    assert "pytest" in commands[1]
    ci = (ROOT / ".ci" / "run").read_text()
    install = commands[1].split("&&")[2].strip()
    assert install in ci and "python -m pytest -q" in ci


def test_every_scenario_file_validates():
    from mmb_lite.scenario import load

    for path in (ROOT / "scenarios").glob("*.toml"):
        load(path)
