"""The blocks of a page written between two marker lines (``<!-- NAME:begin -->`` …
``<!-- NAME:end -->``): finding, reading and replacing them, and the comment that
heads a generated block.
"""

from __future__ import annotations

from drake_mm.docs.stamps import NUMBERS_DIR, stamp_text

def markers(marker: str) -> tuple[str, str]:
    """The begin and end lines of a block: ``<!-- marker:begin -->``, ``<!-- marker:end -->``."""
    return f"<!-- {marker}:begin -->", f"<!-- {marker}:end -->"


def replace_block(text: str, marker: str, body: str) -> str:
    """``text`` with the lines between the two marker lines replaced by ``body``.

    Parameters
    ----------
    text : str
        The page.
    marker : str
        The block's name (see :func:`markers`); each marker line must occur once.
    body : str
        The new block (a final newline is added if missing).

    Returns
    -------
    str
        The page with the marker lines kept and everything between them ``body``.

    Raises
    ------
    ValueError
        A marker line missing, repeated, or the end before the begin.
    """
    begin, end = markers(marker)
    lines = text.splitlines(keepends=True)
    where = {m: [i for i, line in enumerate(lines) if line.strip() == m] for m in (begin, end)}
    for m, found in where.items():
        if len(found) != 1:
            raise ValueError(f"{m!r} occurs {len(found)} times (once expected)")
    i, j = where[begin][0], where[end][0]
    if j < i:
        raise ValueError(f"{end!r} comes before {begin!r}")
    if body and not body.endswith("\n"):
        body += "\n"
    return "".join(lines[:i + 1]) + body + "".join(lines[j:])


def read_block(text: str, marker: str) -> str:
    """What lies between the two marker lines (see :func:`replace_block`)."""
    begin, end = markers(marker)
    lines = text.splitlines(keepends=True)
    i = [k for k, line in enumerate(lines) if line.strip() == begin]
    j = [k for k, line in enumerate(lines) if line.strip() == end]
    if len(i) != 1 or len(j) != 1 or j[0] < i[0]:
        raise ValueError(f"no single block {marker!r} in the text")
    return "".join(lines[i[0] + 1:j[0]])


def block_body(stamp: dict, name: str, table_text: str) -> str:
    """A generated block: a comment naming its source and stamp, then the table."""
    return (f"<!-- generated from {NUMBERS_DIR.as_posix()}/{name}.json "
            f"({stamp_text(stamp)}): edit the source, not this block -->\n" + table_text)
