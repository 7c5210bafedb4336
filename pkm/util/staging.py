"""Write a set of files all-or-nothing into an output folder."""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from pkm.errors import PkmError

__all__ = ["staged_output"]


@contextmanager
def staged_output(out, names_in_order: list[str] | None = None):
    """Yield a staging folder inside ``out``; on success move its files into ``out``.

    Files are moved in ``names_in_order`` (then any others, sorted), so the file
    that marks completion can go last. On any error nothing is moved and the
    staging folder is removed: no partial set of files is left behind.

    Raises:
        PkmError: ``out`` cannot be created or written (names the folder).
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=".partial-", dir=out))
    except OSError as exc:
        raise PkmError(f"cannot write to output folder '{out}': {exc.strerror or exc}") from None
    try:
        yield stage
        names = list(names_in_order or [])
        names += sorted(p.name for p in stage.iterdir() if p.name not in names)
        for n in names:
            os.replace(stage / n, out / n)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
