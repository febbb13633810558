"""The course as notebooks, and what a lesson needs to run as a script or a notebook.

The lessons in ``tutorials/`` are plain scripts in Jupytext's *percent* format: ``# %%``
starts a code cell, ``# %% [markdown]`` a text cell. Each script stays the one source —
it runs with ``python``, opens as a notebook in JupyterLab or VS Code (with Jupytext),
and :func:`write_notebooks` (``mmb-lite course notebooks OUT``) writes unexecuted
``.ipynb`` files for a course that hands out notebooks. The lesson's docstring becomes
the notebook's first, markdown cell. A notebook holds no path of the machine it was
written on: ``OUT/scenarios/`` receives a copy of the scenario files, and a lesson finds
them with :func:`scenario_path` — beside its own folder when it runs as a script, beside
the notebook (the kernel's working folder) when it runs as one.

A lesson writes each figure with :func:`save_figure` (or, for a file a library function
wrote, :func:`show_file`): as a script that writes the file; under an IPython kernel it
also displays the image, so an executed notebook holds every figure the lesson writes.

Needs the optional extra for notebooks: ``pip install "mmb-lite[course]"`` (jupytext,
nbclient, ipykernel).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from typing import Callable

from .errors import ScenarioError

LESSON_GLOB = "[0-9][0-9]_*.py"
SCENARIO_GLOB = "*.toml"


def default_lessons() -> Path:
    """``tutorials/`` of the checkout this package runs from, else of the current folder."""
    here = Path(__file__).resolve().parent.parent / "tutorials"
    return here if here.is_dir() else Path.cwd() / "tutorials"


# ------------------------------------------------------------------ inside a lesson
def in_notebook() -> bool:
    """True when running under an IPython kernel (a notebook), False as a script (also
    one that has imported ipykernel, as a test runner may)."""
    if "ipykernel" not in sys.modules:
        return False
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None and hasattr(ipython, "get_ipython") else None
    return getattr(shell, "kernel", None) is not None


def lesson_main(main: Callable[[list[str] | None], object]) -> None:
    """Run a lesson's ``main(argv)``: with the command line as a script, with no arguments
    as a notebook cell (a kernel's own ``argv`` is not the lesson's). Bad input — a
    ``--out`` folder holding a file the lesson did not write, a malformed scenario — is one
    ``error:`` line on stderr and exit code 2 (``SystemExit(2)``), not a traceback; the
    file is left as it was."""
    try:
        main(None if "ipykernel" not in sys.modules else [])
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def scenario_path(name: str, lesson_file: str | None = None) -> Path:
    """The scenario file ``name``: ``scenarios/`` beside the lesson's folder (``lesson_file``,
    the script's ``__file__``; None in a notebook), else ``scenarios/`` in or above the
    current folder (a notebook's own folder). :class:`ScenarioError` names where it looked."""
    places = []
    if lesson_file:
        places.append(Path(lesson_file).resolve().parent.parent / "scenarios")
    places += [Path.cwd() / "scenarios", Path.cwd().parent / "scenarios"]
    for folder in places:
        if (folder / name).is_file():
            return folder / name
    raise ScenarioError(name, "", "no such scenario file in " + ", ".join(str(p) for p in places))


def show_file(path: str | Path) -> Path:
    """Display the image file ``path`` when running in a notebook; return ``path``."""
    path = Path(path)
    if in_notebook():
        from IPython.display import Image, display

        display(Image(filename=str(path)))
    return path


def save_figure(fig, path: str | Path, dpi: float | None = None, **savefig_kwargs) -> Path:
    """Write ``fig`` to ``path`` (drawn once: :func:`mmb_lite.viz.canvas.render`; replacing
    only a figure mmb-lite wrote there: :func:`mmb_lite.files.write_output`) and, in a
    notebook, display it; return ``path``."""
    from .files import write_output
    from .viz.canvas import render

    data = render(fig, Path(path).suffix.lstrip(".") or "png", dpi, **savefig_kwargs)
    return show_file(write_output(path, data, "a figure"))


def in_background(fn, *args):
    """Start ``fn(*args)`` in a second process; return a function that waits for its
    result and returns it — so that a lesson runs two independent parts on two cores.

    The second process is forked (it needs nothing pickled but the result) and is a
    daemon: it ends with the lesson, also when the lesson stops on an error. Where fork is
    not available (Windows), or in a notebook (whose kernel runs threads, which a fork
    does not copy), nothing is started and ``fn`` runs when the returned function is
    called. If ``fn`` fails in the second process, the returned function raises
    :class:`RuntimeError` with its one-line message (an mmb-lite error, e.g. a run
    directory that is not the lesson's, prints no traceback; any other error's traceback
    is printed by the second process).
    """
    import multiprocessing

    if in_notebook() or "fork" not in multiprocessing.get_all_start_methods():
        return lambda: fn(*args)
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    name = getattr(fn, "__name__", repr(fn))

    def child():
        from .errors import MMBError

        try:
            send.send((True, fn(*args)))
        except MMBError as exc:
            send.send((False, str(exc)))
        except BaseException as exc:
            import traceback

            traceback.print_exc()
            send.send((False, f"{type(exc).__name__}: {exc}"))

    process = ctx.Process(target=child, daemon=True)
    process.start()
    send.close()                    # the child holds the only sending end: its death ends the pipe

    def result():
        try:
            ok, value = receive.recv()
        except EOFError:
            process.join()
            raise RuntimeError(f"{name} died in its process (exit code {process.exitcode})") from None
        process.join()
        if not ok:
            raise RuntimeError(value)
        return value
    return result


# ------------------------------------------------------------------ the notebooks
def lesson_notebook(path: Path):
    """The notebook (nbformat node) of one lesson script, not executed."""
    from .files import read_text

    return _notebook(read_text(path), Path(path))   # a regular file only: a FIFO is refused, not waited on


def _notebook(text: str, path: Path):
    import jupytext
    import nbformat

    text = text.replace("\r\n", "\n").replace("\r", "\n")     # as open() reads it
    nb = jupytext.reads(text, fmt="py:percent")
    cells = nb.cells
    if cells and cells[0].cell_type == "code":
        try:
            tree = ast.parse(cells[0].source or "\n")
        except (SyntaxError, ValueError) as exc:            # ValueError: a NUL byte
            raise ScenarioError(str(path), "", f"is not a Python lesson script ({type(exc).__name__}: "
                                f"{str(exc)[:80]})") from None
        doc = ast.get_docstring(tree, clean=True) if tree.body else None
        if doc:
            rest = cells[0].source.split('"""', 2)[2].lstrip("\n") if cells[0].source.count('"""') >= 2 else ""
            title, _, body = doc.partition("\n")
            new = [nbformat.v4.new_markdown_cell(f"# {title}\n{body}")]
            if rest.strip():
                new.append(nbformat.v4.new_code_cell(rest))
            cells[:1] = new
    for i, cell in enumerate(nb.cells):             # fixed ids: the same lesson, the same bytes
        cell["id"] = f"cell-{i:02d}"
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata.pop("jupytext", None)
    return nb


def _pack_text(path: Path, limit: int) -> str:
    """The text of a file of a course pack: a regular file in its folder (a link, a FIFO or a
    folder where it belongs is :class:`ScenarioError` naming it), at most ``limit`` bytes, UTF-8."""
    from .files import FileError, Folder

    try:
        with Folder.open(path.parent, label=str(path.parent), follow=True) as folder:
            data = folder.read(path.name, limit)
    except FileError as exc:
        raise ScenarioError(str(path), "", f"a file of the course pack: {exc.expected}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(str(path), "", "a file of the course pack: not UTF-8 text") from None


def _pack_scenario(path: Path) -> bytes:
    """A scenario file of the pack (:func:`_pack_text`), which must parse as TOML."""
    import tomllib

    from .scenario.limits import MAX_FILE_BYTES

    text = _pack_text(path, MAX_FILE_BYTES)
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "", f"a scenario of the course pack: not TOML ({str(exc)[:80]})") from None
    return text.encode("utf-8")


def write_notebooks(out: str | Path, lessons: str | Path | None = None, force: bool = False) -> list[Path]:
    """Write ``OUT/NN_topic.ipynb`` for every lesson and ``OUT/scenarios/*.toml``; the paths.

    A file already there with the content this would write is left as it is. One that
    differs is replaced only with ``force``; otherwise nothing is written and
    :class:`ScenarioError` names it. A symbolic link, a folder or a FIFO where a notebook
    or scenario belongs is never followed or replaced: :class:`ScenarioError` naming it.
    """
    try:
        import jupytext  # noqa: F401
        import nbformat
    except ImportError:
        raise ScenarioError("course notebooks", "", 'needs the [course] extra: pip install "mmb-lite[course]"') from None
    from .files import Folder
    from .scenario.limits import MAX_FILE_BYTES

    if not str(out).strip():
        raise ScenarioError("OUT", "", "expected a folder path, got an empty string")
    if lessons is not None and not str(lessons).strip():
        raise ScenarioError("--lessons", "", "expected the lessons' folder, got an empty string")
    src = Path(lessons) if lessons is not None else default_lessons()
    try:
        scripts = sorted(src.glob(LESSON_GLOB))
    except OSError as exc:                          # a name too long, ...
        raise ScenarioError("--lessons", "", f"cannot list {src} ({exc.strerror or exc})") from None
    if not scripts:
        raise ScenarioError("--lessons", "", f"expected a folder with lesson scripts NN_topic.py, got {src}")
    scenarios = sorted((src.resolve().parent / "scenarios").glob(SCENARIO_GLOB))
    # the files found in the pack (not named by the user): regular files, never followed
    # through a link, bounded; a scenario must be TOML
    books = {f"{s.stem}.ipynb": nbformat.writes(_notebook(_pack_text(s, MAX_FILE_BYTES), s)).encode("utf-8")
             for s in scripts}
    data = {f"scenarios/{s.name}": _pack_scenario(s) for s in scenarios}
    with Folder.open(out, create=True, label=str(out), follow=True) as top:
        sub = top.sub("scenarios", create=True) if data else None
        try:
            plan = []
            for rel, content in {**books, **data}.items():
                folder, name = (sub, rel.split("/", 1)[1]) if rel.startswith("scenarios/") else (top, rel)
                assert folder is not None          # sub is made whenever there are scenarios
                kind = folder.expect(name, ("missing", "file"), "a notebook" if rel.endswith(".ipynb") else "a scenario")
                if kind == "file":
                    if folder.read(name) == content:
                        continue
                    if not force:
                        raise ScenarioError(folder.where(name), "", "exists and differs from what this would write: "
                                            "left alone (--force replaces it)")
                plan.append((folder, name, content))
            for folder, name, content in plan:
                folder.write_atomic(name, content, fsync=False)
        finally:
            if sub is not None:
                sub.close()
    return [Path(out) / rel for rel in books]
