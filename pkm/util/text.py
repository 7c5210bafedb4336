"""Bounded text of user input for error messages (never an unbounded repr)."""

from __future__ import annotations

import reprlib

__all__ = ["MAX_REPR", "brief", "path_text"]

#: Longest repr of user input put into a message, characters.
MAX_REPR = 80

_R = reprlib.Repr()
_R.maxlevel = 2
_R.maxlist = _R.maxtuple = _R.maxdict = _R.maxset = 4
_R.maxstring = _R.maxother = MAX_REPR - 20


def brief(value, limit: int = MAX_REPR) -> str:
    """A repr of ``value`` of at most ``limit`` characters, bounded in time too
    (nested and shared containers such as YAML alias bombs are cut by depth and
    length before they are expanded).

    Args:
        value: Any object (typically user input).
        limit: Maximum length of the result, characters.

    Returns:
        The repr, cut with ``...`` when longer.
    """
    try:
        text = _R.repr(value)
    except Exception:  # a broken __repr__ of a user object
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def path_text(path, limit: int = 80) -> str:
    """A file path for a message, at most ``limit`` characters: a long one keeps its end
    (the file name and the folders nearest to it) behind ``...``."""
    text = str(path)
    return text if len(text) <= limit else "..." + text[len(text) - (limit - 3) :]
