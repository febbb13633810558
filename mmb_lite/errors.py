"""The errors a user can cause, reported in the user's terms.

Every error that bad input can produce is a :class:`ScenarioError` (or a subclass).
Its message is one line naming the file, the key path and what was expected, e.g.::

    scenarios/x.toml: learner.beta: expected a number in (0, 1), got 1.5

The CLI prints that line after ``error:`` and exits with code 2.
"""

from __future__ import annotations


class MMBError(Exception):
    """Base class of every error mmb-lite raises on purpose."""


class ScenarioError(MMBError, ValueError):
    """Bad input: a malformed scenario, an unknown plugin, an impossible parameter.

    Parameters
    ----------
    source : str
        Where the value came from: a file path, ``--set key=value`` or ``<dict>``.
    key : str
        Dotted key path (``world.chemicals[1].sigma``); empty for the whole file.
    expected : str
        What was expected, and what was found.
    """

    def __init__(self, source: str, key: str, expected: str):
        self.source, self.key, self.expected = source, key, expected
        where = f"{_oneline(source)}: {_oneline(key)}" if key else _oneline(source)
        super().__init__(f"{where}: {_oneline(expected)}")


def _oneline(text: object) -> str:
    """Escape control characters (a key may contain a newline) so a message stays one line."""
    line = str(text)
    if line.isprintable():              # the usual case, checked in one call
        return line
    return "".join(ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in line)


class UnknownPluginError(ScenarioError):
    """A plugin name that no installed distribution provides."""


class SimulationError(MMBError, RuntimeError):
    """The physics produced a non-finite state (a bug or an impossible model)."""

    def __init__(self, message: str, sim_time: float):
        self.sim_time = sim_time
        super().__init__(f"{message} at sim time {sim_time:.3f} s")
