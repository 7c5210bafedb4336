"""Write a set of files all-or-nothing into an output folder.

Files are written into a staging folder inside the output folder, then moved
into place by renames only when everything succeeded. A file already in the
folder is replaced only when pkm-kinematics wrote it there itself in an earlier
run and it is unchanged since (its name and sha256 are kept in the manifest
``.pkm-outputs.json`` of the folder), or with ``force=True`` (``--force``).
Anything else (a file of the user's, a folder or a symlink in the way) is an
error naming it, raised before any file moves.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from pkm.errors import PkmError

__all__ = ["MANIFEST", "staged_output"]

#: Name of the manifest of files written by pkm-kinematics in an output folder.
MANIFEST = ".pkm-outputs.json"

_MAX_NAME = 200  # longest output file name shown in a message


def _short(s, n: int = _MAX_NAME) -> str:
    s = str(s)
    return s if len(s) <= n else s[: n - 3] + "..."


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_manifest(out: Path) -> dict[str, str]:
    """``{name: sha256}`` of the files recorded in ``out``'s manifest ({} if none or unreadable)."""
    p = out / MANIFEST
    try:
        if p.is_symlink() or not p.is_file() or p.stat().st_size > 1 << 20:
            return {}
        d = json.loads(p.read_text(encoding="utf-8"))
        files = d.get("files") if isinstance(d, dict) else None
        if not isinstance(files, dict):
            return {}
        return {k: v for k, v in files.items() if isinstance(k, str) and isinstance(v, str)}
    except (OSError, ValueError, UnicodeDecodeError):
        return {}


def _check_name(n) -> str:
    if (
        not isinstance(n, str)
        or not n
        or n in (".", "..", MANIFEST)
        or "/" in n
        or "\0" in n
        or os.sep in n
        or n.startswith(".partial-")
    ):
        raise PkmError(f"invalid output file name {_short(repr(n))}")
    return n


#: ends a refusal that --force does not lift (folders and special files are never replaced)
_UNFORCEABLE = "; refusing to replace it (move it away: --force replaces only files)"


def _refusal(why: str) -> PkmError:
    """The error for a blocked output file, with the remedy that applies."""
    if why.endswith(_UNFORCEABLE):
        return PkmError(why)
    return PkmError(f"{why}; refusing to replace it (use --force, force=True)")


def _blocker(out: Path, n: str, manifest: dict[str, str], force: bool) -> str | None:
    """Why ``out / n`` may not be replaced (None: it may)."""
    dest = out / n
    if dest.is_symlink():
        return None if force else f"'{_short(dest)}' is a symbolic link"
    if not dest.exists():
        return None
    if dest.is_dir():
        return f"'{_short(dest)}' is a folder{_UNFORCEABLE}"
    if not dest.is_file():
        return f"'{_short(dest)}' is not a regular file{_UNFORCEABLE}"
    if force:
        return None
    try:
        if manifest.get(n) == _sha256(dest):
            return None
    except OSError:
        pass
    return f"'{_short(dest)}' already exists and was not written by pkm-kinematics (or was changed since)"


def _check_out(out) -> Path:
    if out is None or isinstance(out, bool) or not isinstance(out, (str, os.PathLike)):
        raise PkmError(f"output folder must be a path, got {_short(repr(out), 80)}")
    s = os.fspath(out)
    if isinstance(s, bytes) or not s.strip() or "\0" in s:
        raise PkmError(f"output folder must be a non-empty path, got {_short(repr(s), 80)}")
    return Path(s)


def _mkdirs(out: Path) -> list[Path]:
    """Create ``out`` and missing parents; return the folders created (deepest first)."""
    created = []
    p = out
    while not p.exists() and not p.is_symlink() and p != p.parent:
        created.append(p)
        p = p.parent
    for d in reversed(created):
        d.mkdir()
    return created


def _oserror(out: Path, exc: OSError) -> PkmError:
    what = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        what = "no space left on the device"
    return PkmError(f"cannot write to output folder '{_short(out)}': {what}; nothing was written")


@contextmanager
def staged_output(out, names_in_order: list[str] | None = None, *, force: bool = False):
    """Yield a staging folder inside ``out``; on success move its files into ``out``.

    Files are moved in ``names_in_order`` (then any others, sorted), so the file
    that marks completion can go last. On any error (including Ctrl-C) nothing
    is moved, files already moved are put back, the staging folder is removed,
    and ``out`` is removed again if this call created it.

    Args:
        out: Output folder (created when missing); ``""`` is an error.
        names_in_order: File names to move first, in this order. They are
            checked before the body runs, so a blocked output fails early.
        force: Replace files of the same name already in ``out`` even when
            pkm-kinematics did not write them (never a folder).

    Raises:
        PkmError: ``out`` is not a usable folder, cannot be written (full disk,
            no permission), or a file would replace one of the user's (the
            message names it). Nothing is written then.
    """
    out = _check_out(out)
    names_first = [_check_name(n) for n in (names_in_order or [])]
    if out.exists() and not out.is_dir():
        raise PkmError(f"output folder '{_short(out)}' exists and is not a folder")
    manifest = _read_manifest(out) if out.is_dir() else {}
    for n in names_first:
        why = _blocker(out, n, manifest, force)
        if why:
            raise _refusal(why)
    try:
        created = _mkdirs(out)
    except OSError as exc:
        raise _oserror(out, exc) from None
    stage = None
    done = False
    try:
        try:
            stage = Path(tempfile.mkdtemp(prefix=".partial-", dir=out))
        except OSError as exc:
            raise _oserror(out, exc) from None
        try:
            yield stage
        except OSError as exc:
            raise _oserror(out, exc) from None
        names = list(names_first)
        names += sorted(p.name for p in stage.iterdir() if p.name not in names)
        for n in names:
            _check_name(n)
            if not (stage / n).is_file() or (stage / n).is_symlink():
                raise PkmError(f"output '{_short(n)}' is not a file")
        manifest = _read_manifest(out)
        for n in names:
            why = _blocker(out, n, manifest, force)
            if why:
                raise _refusal(why)
        try:
            _commit(out, stage, names, manifest)
        except OSError as exc:
            raise _oserror(out, exc) from None
        done = True
    finally:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        if not done:
            for d in created:
                try:
                    d.rmdir()
                except OSError:
                    break


def _commit(out: Path, stage: Path, names: list[str], manifest: dict[str, str]) -> None:
    """Move the staged files into ``out``; on any failure restore ``out`` exactly."""
    new = {n: _sha256(stage / n) for n in names}
    keep = {}
    for n, h in manifest.items():  # entries of earlier runs whose file is still as written
        p = out / n
        try:
            if n not in new and p.is_file() and not p.is_symlink() and _sha256(p) == h:
                keep[n] = h
        except OSError:
            continue
    (stage / MANIFEST).write_text(
        json.dumps({"written_by": "pkm-kinematics", "files": {**keep, **new}}, indent=1, sort_keys=True),
        encoding="utf-8",
    )
    backup = Path(tempfile.mkdtemp(prefix=".partial-old-", dir=out))
    moved: list[str] = []  # names whose new file is in place
    saved: list[str] = []  # names whose old file is in backup
    try:
        for n in [*names, MANIFEST]:
            dest = out / n
            if dest.exists() or dest.is_symlink():
                os.replace(dest, backup / n)
                saved.append(n)
            os.replace(stage / n, dest)
            moved.append(n)
    except BaseException:
        for n in moved:
            try:
                os.unlink(out / n)
            except OSError:
                pass
        for n in saved:
            try:
                os.replace(backup / n, out / n)
            except OSError:
                pass
        raise
    finally:
        shutil.rmtree(backup, ignore_errors=True)
