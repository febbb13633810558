"""``mmb-lite validate`` (a scenario file, resolved) and ``mmb-lite plugins`` (every
installed plugin with its parameters)."""

from __future__ import annotations

import sys

from ..errors import _oneline
from .arguments import load_scenario


def add_parsers(sub) -> None:
    v = sub.add_parser("validate", help="check a scenario file and print it resolved")
    v.add_argument("scenario")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    v.add_argument("--backend", help="also check this backend's table")

    sub.add_parser("plugins", help="list every plugin group, name, provider and parameters")


def cmd_validate(args) -> int:
    sc = load_scenario(args)
    sys.stdout.write(sc.to_toml())
    print(f"# {_oneline(args.scenario)}: valid", file=sys.stderr)
    return 0


def cmd_plugins(args) -> int:
    from ..plugins import GROUPS, registry

    reg = registry()
    for group in GROUPS:
        print(f"[mmb_lite.{group}]")
        for name in reg.names(group):
            info = reg.info(group, name)
            cls = reg.load(group, name)
            doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
            print(f"  {name:<18} {info.target}  ({info.distribution})")
            if doc:
                print(f"      {doc}")
            for prm in getattr(cls, "PARAMS", ()):
                default = "required" if prm.required else repr(prm.default)
                print(f"      {prm.name} = {default}  # {prm.describe()}: {prm.doc}")
        print()
    return 0


COMMANDS = {"validate": cmd_validate, "plugins": cmd_plugins}
