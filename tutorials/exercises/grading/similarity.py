"""How alike two submissions are, token by token — for the teacher, never a verdict.

A file becomes the sequence of its Python tokens with every name, number and string
replaced by a placeholder (``ID``, ``NUM``, ``STR``) and comments and blank lines
dropped, so renaming variables or reformatting changes nothing. Its fingerprint is the
set of its :data:`K`-token windows, minus the windows of the exercise's own template (the
code every student was handed). :func:`similarity` is the Jaccard index of two
fingerprints: 1.0 for the same code under other names, near 0 for unrelated code.
"""

from __future__ import annotations

import io
import itertools
import keyword
import token
import tokenize
from pathlib import Path

K = 5
SKIP = {token.COMMENT, token.NL, token.NEWLINE, token.INDENT, token.DEDENT, token.ENCODING, token.ENDMARKER}


def tokens(source: str) -> list[str]:
    """The normalised tokens of ``source`` (an unreadable file gives what was read)."""
    out = []
    try:
        for tok in tokenize.generate_tokens(io.StringIO(source).readline):
            if tok.type in SKIP:
                continue
            if tok.type == token.NAME:
                out.append(tok.string if keyword.iskeyword(tok.string) else "ID")
            elif tok.type == token.NUMBER:
                out.append("NUM")
            elif tok.type == token.STRING:
                out.append("STR")
            else:
                out.append(tok.string)
    except (tokenize.TokenError, IndentationError, SyntaxError):
        pass
    return out


def _docstring_free(toks: list[str]) -> list[str]:
    return [t for t in toks if t != "STR"]


def fingerprint(source: str, base: frozenset = frozenset()) -> frozenset:
    """The set of K-token windows of ``source`` not in ``base`` (the template's windows)."""
    t = _docstring_free(tokens(source))
    return frozenset(tuple(t[i:i + K]) for i in range(len(t) - K + 1)) - base


def similarity(a: frozenset, b: frozenset) -> float:
    """Jaccard index of two fingerprints (0 when either is empty)."""
    if not a or not b:
        return 0.0
    return len(a & b) / len(a | b)


def report_texts(texts: dict[str, str], reference: Path | None, template: Path | None) -> list[tuple[str, str, float]]:
    """``(a, b, similarity)`` for every pair of submissions (``texts``: student -> source) and
    each against the reference solution (named ``reference``), the most similar first."""
    base = fingerprint(template.read_text(encoding="utf-8", errors="replace")) if template and template.is_file() \
        else frozenset()
    prints = {name: fingerprint(text, base) for name, text in texts.items()}
    pairs = [(a, b, similarity(prints[a], prints[b])) for a, b in itertools.combinations(sorted(prints), 2)]
    if reference is not None and reference.is_file():
        ref = fingerprint(reference.read_text(encoding="utf-8", errors="replace"), base)
        pairs += [(a, "reference", similarity(prints[a], ref)) for a in sorted(prints)]
    return sorted(pairs, key=lambda p: (-p[2], p[0], p[1]))
