"""The documentation cannot drift from the code."""

import re

from mmb_lite.reference import MARKER, reference_markdown

from helpers import ROOT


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


_REPO_PATH = re.compile(r"`((?:benchmarks|docs|studies|scenarios|tutorials|mmb_lite|tests)/[^`\s]*)`")


def test_every_file_and_test_the_docs_name_exists():
    """A path in backticks in README.md, tutorials/README.md or docs/ names a file of the
    repository, and ``tests/FILE.py::test_name`` (or ``test_prefix_*``) a test in it."""
    docs = [ROOT / "README.md", ROOT / "tutorials" / "README.md", *sorted((ROOT / "docs").glob("**/*.md"))]
    missing = []
    for doc in docs:
        for tok in _REPO_PATH.findall(doc.read_text(encoding="utf-8")):
            path, _, test = tok.partition("::")
            path = path.rstrip(".,;:)")
            if any(ch in path for ch in "*<>{}$") or re.search(r"/[A-Z]+(\.|/|$)", path):   # patterns, NAME.toml
                continue
            if not (ROOT / path).exists():
                missing.append(f"{doc.relative_to(ROOT)}: {tok}")
            elif test:
                names = re.findall(r"^def (test_\w+)", (ROOT / path).read_text(encoding="utf-8"), flags=re.M)
                want = test.split("[")[0]
                if not any(n.startswith(want[:-1]) if want.endswith("*") else n == want for n in names):
                    missing.append(f"{doc.relative_to(ROOT)}: {tok}")
    assert not missing, "the docs name what is not there:\n" + "\n".join(missing)
