"""Reading input files safely: regular files only, with a byte bound.

Every file pkm-kinematics reads (URDF/MJCF text, closure sidecars, G-code, path
descriptions, output manifests) goes through :func:`read_bytes_bounded` /
:func:`read_text_bounded`. The path is opened without blocking (a FIFO without a
writer cannot hang the open), the opened file must be a regular file once
symbolic links are resolved (a FIFO, a device such as ``/dev/zero``, a socket or a
folder is refused), and at most ``limit`` bytes are read (one more tells that the
file is larger than the limit, whatever its ``stat`` size says). A file that an
interrupted pkm-kinematics write left in an inconsistent folder (its commit journal
:data:`JOURNAL` is still there, naming the file) is refused too, so an old URDF is
never read beside a new sidecar.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from pkm.errors import PkmError
from pkm.util.text import brief

__all__ = ["JOURNAL", "interrupted_write", "read_bytes_bounded", "read_text_bounded"]

#: Name of the commit journal :mod:`pkm.util.staging` keeps in an output folder while it moves files.
JOURNAL = ".pkm-commit.json"

_MAX_JOURNAL = 1 << 20


def interrupted_write(path) -> bool:
    """True when ``path``'s folder holds the journal of an unfinished commit naming it
    (the folder is then a mix of old and new outputs until the command is re-run)."""
    p = Path(path)
    j = p.parent / JOURNAL
    try:
        st = os.lstat(j)
    except OSError:
        return False
    if not stat.S_ISREG(st.st_mode) or st.st_size > _MAX_JOURNAL:
        return False
    try:
        with open(j, "rb") as f:
            d = json.loads(f.read(_MAX_JOURNAL).decode("utf-8"))
        names = d.get("names", []) if isinstance(d, dict) else []
        return p.name in names
    except (OSError, ValueError):
        return True  # a journal being written: treat the folder as in flux


def _plain(path) -> str:
    s = os.fspath(path)
    s = s.decode("utf-8", "replace") if isinstance(s, bytes) else s
    return s if len(s) <= 200 else s[:197] + "..."


def read_bytes_bounded(path, limit: int, what: str, error: type[PkmError] = PkmError) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Args:
        path: A str or PathLike (symbolic links are followed).
        limit: Largest accepted size, bytes.
        what: What the file is, for messages (``"closure sidecar"``, ``"tool path"``).
        error: The PkmError subclass raised.

    Raises:
        PkmError (``error``): no such file (also a dangling link), not a regular file
            (FIFO, device, socket, folder), unreadable, larger than ``limit`` bytes, or
            left inconsistent by an interrupted write; the message names the file.
    """
    name = brief(os.fspath(path), 200) if isinstance(path, (str, os.PathLike)) else brief(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        why = "a dangling symbolic link" if os.path.islink(path) else "no such file"
        raise error(f"cannot read {what} {name}: {why}") from None
    except (OSError, TypeError, ValueError) as exc:
        raise error(f"cannot read {what} {name}: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = (
                "a folder"
                if stat.S_ISDIR(st.st_mode)
                else "a FIFO (named pipe)"
                if stat.S_ISFIFO(st.st_mode)
                else "a device"
                if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "a socket"
                if stat.S_ISSOCK(st.st_mode)
                else "not a regular file"
            )
            raise error(f"cannot read {what} {name}: it is {kind}, not a regular file")
        if st.st_size > limit:
            raise error(f"{_plain(path)}: {what} larger than {limit} bytes ({st.st_size}, more than the limit {limit})")
        os.set_blocking(fd, True)
        chunks, n = [], 0
        while n <= limit:
            b = os.read(fd, min(1 << 20, limit + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
        if n > limit:
            raise error(f"{_plain(path)}: {what} larger than {limit} bytes (more than the limit {limit})")
    except OSError as exc:
        raise error(f"cannot read {what} {name}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if interrupted_write(path):
        raise error(
            f"cannot read {what} {name}: an interrupted pkm-kinematics write left its folder incomplete "
            f"({JOURNAL} is there); re-run the command that wrote it"
        )
    return b"".join(chunks)


def read_text_bounded(path, limit: int, what: str, error: type[PkmError] = PkmError) -> str:
    """The UTF-8 text of the regular file ``path`` (see :func:`read_bytes_bounded`), with
    universal newlines (``\\r\\n`` and ``\\r`` read as ``\\n``, as :func:`open` reads text).

    Raises:
        PkmError (``error``): as :func:`read_bytes_bounded`, or the file is not UTF-8.
    """
    data = read_bytes_bounded(path, limit, what, error)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        name = brief(os.fspath(path), 200)
        raise error(f"cannot read {what} {name}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return text.replace("\r\n", "\n").replace("\r", "\n")  # universal newlines, as open() reads text
