"""One line for the user from any exception: the first line of its message, or its type's name."""

from __future__ import annotations


def first_line(exc: BaseException, limit: int | None = None) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0] if text else type(exc).__name__
    return line if limit is None else line[:limit]
