"""What the sub-commands share: the parser with the CLI's one ``error:`` line, and the
checks of the arguments several commands take (a path, seconds of simulated time, the
scenario with its ``--set`` and ``--backend``)."""

from __future__ import annotations

import argparse

from ..errors import ScenarioError, _oneline


class Parser(argparse.ArgumentParser):
    """argparse with the CLI's one ``error:`` line (its control characters escaped) for a
    bad flag or value, instead of a usage block and a second line."""

    def error(self, message: str):
        self.exit(2, f"error: {_oneline(self.prog)}: {_oneline(message)} (see {_oneline(self.prog)} --help)\n")


def nonempty(value: str, what: str, expected: str) -> str:
    """A path argument; ``''`` (which ``Path`` would read as the current folder) is an error."""
    if not value.strip():
        raise ScenarioError(what, "", f"expected {expected}, got an empty string")
    return value


def seconds(value: float, flag: str, high: float) -> None:
    """``value`` seconds of simulated time, in [0.1, ``high``]."""
    if not 0.1 <= value <= high:
        raise ScenarioError(flag, "", f"expected seconds of simulated time in [0.1, {high:g}], got {value}")


def load_scenario(args):
    """The scenario of ``args.scenario`` with ``args.overrides``; ``args.backend`` (if any)
    must name an installed backend whose ``[backend.NAME]`` table validates."""
    from ..scenario import load

    sc = load(nonempty(args.scenario, "SCENARIO", "a scenario file"), overrides=args.overrides)
    if getattr(args, "backend", None) is not None:
        nonempty(args.backend, "--backend", "a backend name")
        from ..plugins import registry

        registry().load("backends", args.backend, "--backend", "")
        sc.backend_params(args.backend)
    return sc
