"""The course as notebooks: every lesson script, opened as a Jupyter notebook.

The lessons in ``tutorials/`` are plain scripts in Jupytext's *percent* format: ``# %%``
starts a code cell, ``# %% [markdown]`` a text cell. Each script stays the one source —
it runs with ``python``, opens as a notebook in JupyterLab or VS Code (with Jupytext),
and :func:`write_notebooks` (``mmb-lite course notebooks OUT``) writes unexecuted
``.ipynb`` files for a course that hands out notebooks. The lesson's docstring becomes
the notebook's first, markdown cell; a code cell after it sets ``__file__`` to the
script's path, so the notebook finds ``scenarios/`` beside the lessons' folder.

Needs the optional extra: ``pip install "mmb-lite[course]"`` (jupytext, nbclient,
ipykernel).
"""

from __future__ import annotations

import ast
from pathlib import Path

from .errors import ScenarioError

LESSON_GLOB = "[0-9][0-9]_*.py"


def default_lessons() -> Path:
    """``tutorials/`` of the checkout this package runs from, else of the current folder."""
    here = Path(__file__).resolve().parent.parent / "tutorials"
    return here if here.is_dir() else Path.cwd() / "tutorials"


def lesson_notebook(path: Path):
    """The notebook (nbformat node) of one lesson script, not executed."""
    import jupytext
    import nbformat

    path = Path(path).resolve()
    nb = jupytext.read(path, fmt="py:percent")
    cells = nb.cells
    if cells and cells[0].cell_type == "code":
        tree = ast.parse(cells[0].source or "\n")
        doc = ast.get_docstring(tree, clean=True) if tree.body else None
        if doc:
            rest = cells[0].source.split('"""', 2)[2].lstrip("\n") if cells[0].source.count('"""') >= 2 else ""
            title, _, body = doc.partition("\n")
            md = nbformat.v4.new_markdown_cell(f"# {title}\n{body}".replace("\n\n", "\n\n"))
            new = [md, nbformat.v4.new_code_cell(
                f"__file__ = {str(path)!r}   # the lesson script: lets it find scenarios/ beside tutorials/")]
            if rest.strip():
                new.append(nbformat.v4.new_code_cell(rest))
            cells[:1] = new
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata.pop("jupytext", None)
    return nb


def write_notebooks(out: str | Path, lessons: str | Path | None = None) -> list[Path]:
    """Write ``OUT/NN_topic.ipynb`` for every lesson script; returns the paths."""
    try:
        import jupytext  # noqa: F401
        import nbformat
    except ImportError:
        raise ScenarioError("course notebooks", "", 'needs the [course] extra: pip install "mmb-lite[course]"') from None
    src = Path(lessons) if lessons else default_lessons()
    scripts = sorted(src.glob(LESSON_GLOB))
    if not scripts:
        raise ScenarioError("--lessons", "", f"expected a folder with lesson scripts NN_topic.py, got {src}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ScenarioError("OUT", "", f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    from .files import write_output

    written = []
    for script in scripts:
        nb = lesson_notebook(script)
        target = out / f"{script.stem}.ipynb"
        write_output(target, nbformat.writes(nb).encode("utf-8"), "a notebook")
        written.append(target)
    return written
