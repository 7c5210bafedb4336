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
def staged_output(out, names_in_order: list[str] | None = None, *, force: bool = False):
    """Yield a staging folder inside ``out``; on success move its files into ``out``.

    Files are moved in ``names_in_order`` (then any others, sorted), so the file
    that marks completion can go last. On any error nothing is moved and the
    staging folder is removed: no partial set of files is left behind.

    Args:
        out: Output folder (created when missing).
        names_in_order: File names to move first, in this order.
        force: Replace files of the same name already in ``out``; without it
            such a file is an error naming it, and nothing is written.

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
        clash = [n for n in names if (out / n).exists() or (out / n).is_symlink()]
        if clash and not force:
            raise PkmError(f"'{out / clash[0]}' already exists ({len(clash)} file(s) would be replaced); "
                           "use --force (force=True) to replace them")
        for n in names:
            os.replace(stage / n, out / n)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
