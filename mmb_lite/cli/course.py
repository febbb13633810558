"""``mmb-lite course notebooks``: the lessons written as Jupyter notebooks."""

from __future__ import annotations


def add_parsers(sub) -> None:
    co = sub.add_parser("course", help="the course: write the lessons as Jupyter notebooks")
    co_sub = co.add_subparsers(dest="course_command", metavar="WHAT", required=True)
    nb = co_sub.add_parser("notebooks", help="write one unexecuted .ipynb per lesson (needs the [course] extra)")
    nb.add_argument("out", help="folder for the notebooks")
    nb.add_argument("--lessons", help="the lessons' folder (default: tutorials/ of this checkout)")
    nb.add_argument("--force", action="store_true", help="replace notebooks and scenarios that differ from what "
                    "this writes (never a link or a FIFO)")


def cmd_course(args) -> int:
    from .. import course

    for path in course.write_notebooks(args.out, args.lessons, force=args.force):
        print(f"wrote {path}")
    return 0


COMMANDS = {"course": cmd_course}
