"""Markdown pages with blocks that a command rewrites: the tables of the manual and the README
sit between two marker lines, and the command that measured them replaces what lies between."""

from __future__ import annotations

import os
from pathlib import Path


def check_block(page: Path, start: str, end: str) -> None:
    """Raise ``ValueError`` unless ``page`` can be read and holds the ``start`` and ``end``
    marker lines, in that order: checked before a command spends its time."""
    try:
        text = Path(page).read_text()
    except OSError as error:
        raise ValueError(f"cannot read page {str(page)!r}: {error.strerror}") from None
    if start not in text or end not in text.split(start, 1)[1]:
        raise ValueError(f"{page} has no '{start}' ... '{end}' block")


def rewrite_block(page: Path, start: str, end: str, body: str) -> None:
    """Replace what lies between the ``start`` and ``end`` marker lines of ``page`` with
    ``body`` (the markers stay).

    Raises:
        ValueError: if the page lacks either marker (:func:`check_block`).
    """
    check_block(page, start, end)
    text = Path(page).read_text()
    before, rest = text.split(start, 1)
    Path(page).write_text(f"{before}{start}\n{body}\n{end}{rest.split(end, 1)[1]}")


def link(page: Path, target: Path) -> str:
    """The path of ``target`` as a Markdown link on ``page``: relative to the page's folder,
    with forward slashes."""
    return Path(os.path.relpath(Path(target).resolve(), Path(page).resolve().parent)).as_posix()
