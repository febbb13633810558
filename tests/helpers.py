"""What several test modules share: the repository's paths and running the CLI.

Tests import it as ``from helpers import ...`` (pytest puts ``tests/`` on the path);
``conftest.py`` holds only fixtures and hooks and is never imported by a test.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
"""The repository's root folder."""

SCENARIOS = ROOT / "scenarios"
"""The shipped scenario files."""


def run_cli(scenario, out, overrides, *extra) -> int:
    """``mmb-lite run SCENARIO --out OUT --quiet --set O ...`` plus ``extra``; the exit code."""
    from mmb_lite import cli

    args = ["run", str(scenario), "--out", str(out), "--quiet"]
    for ov in overrides:
        args += ["--set", ov]
    return cli.main(args + list(extra))
