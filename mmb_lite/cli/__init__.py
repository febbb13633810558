"""The ``mmb-lite`` command line: :func:`main` reads the arguments, runs one sub-command and
turns what went wrong into an exit code.

Exit codes: 0 done (converged or not), 2 bad input (one ``error: ...`` line on stderr, no
traceback), 1 internal failure or non-finite physics (with the traceback or the message).

One module per family of sub-commands, each with its ``add_parsers`` and ``COMMANDS``:
:mod:`.run` (``run``, ``run --resume``), :mod:`.inspection` (``validate``, ``plugins``),
:mod:`.drawing` (``plot``, ``compare``, ``walk``, ``animate``), :mod:`.evaluation`
(``evaluate``), :mod:`.course`
(``course notebooks``) and :mod:`.study` (``sweep``, ``report``); :mod:`.arguments` holds
what they share (the parser, the checks of paths, seconds and the scenario).
"""

from __future__ import annotations

import functools
import sys
import traceback
from pathlib import Path

from .. import __version__
from ..errors import ScenarioError, SimulationError, _oneline
from . import course, drawing, evaluation, inspection, run, study
from .arguments import Parser

FAMILIES = (run, inspection, drawing, evaluation, course, study)      # in the order --help lists them


def parser() -> Parser:
    """The whole command line: the top-level flags and every family's sub-commands."""
    p = Parser(
        prog="mmb-lite",
        description="Motor Map Behaviors with an adaptive reward function on a CNN-CPG hexapod.",
        epilog="Start with: mmb-lite run scenarios/paper_exp1.toml --plots",
    )
    p.add_argument("--version", action="version", version=f"mmb-lite {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for family in FAMILIES:
        family.add_parsers(sub)
    return p


COMMANDS = {name: cmd for family in FAMILIES for name, cmd in family.COMMANDS.items()}


@functools.cache
def _shared_parser() -> Parser:
    """:func:`parser`, built once per process (some 12 ms a build: tests and scripts call
    :func:`main` hundreds of times)."""
    return parser()


def main(argv: list[str] | None = None) -> int:
    p = _shared_parser()
    args = p.parse_args(argv)
    for key, value in vars(args).items():       # a list left at its default is the parser's own
        if isinstance(value, list):             # object: a command must not change it for the next call
            setattr(args, key, list(value))
    if args.command is None:
        p.print_help()
        scen = sorted(Path("scenarios").glob("*.toml"))
        if scen:
            print("\nscenarios here: " + ", ".join(str(p) for p in scen))
        print("lessons: tutorials/01_cnn_cell.py ... (see tutorials/README.md)")
        return 0
    try:
        return COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"error: the simulation failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        where = getattr(exc, "rundir", None)
        print("interrupted" + (f"; continue with: mmb-lite run --resume {_oneline(where)}" if where else ""),
              file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)
    except (OSError, UnicodeError, RecursionError, MemoryError) as exc:
        # the last net under the edges (which turn these into ScenarioError themselves):
        # what the operating system or the input refused is bad input, one line, exit 2
        print(f"error: {os_error(exc)}", file=sys.stderr)
        return 2
    except Exception:
        traceback.print_exc()
        return 1


def os_error(exc: BaseException) -> str:
    """One line for an OS error (naming its paths and the system's reason) or for input the
    interpreter could not take (undecodable text, nesting too deep, too large)."""
    if isinstance(exc, OSError):
        paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
        where = " -> ".join(p if len(p) <= 200 else p[:200] + "..." for p in paths)
        return _oneline(f"{where}: {exc.strerror or exc}" if where else f"{exc.strerror or exc}")
    if isinstance(exc, UnicodeError):
        return _oneline(f"input that is not valid text ({type(exc).__name__}: {str(exc)[:120]})")
    if isinstance(exc, RecursionError):
        return "input nested too deeply to be read"
    return "input too large to be read (out of memory)"
