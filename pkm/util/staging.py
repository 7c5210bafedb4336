"""Write a set of files all-or-nothing into an output folder.

Files are written into a staging folder inside the output folder, then moved
into place by renames only when everything succeeded. A file already in the
folder is replaced only when pkm-kinematics wrote it there itself in an earlier
run and it is unchanged since (its name and sha256 are kept in the manifest
``.pkm-outputs.json`` of the folder), or with ``force=True`` (``--force``).
Anything else (a file of the user's, a folder or a symlink in the way) is an
error naming it, raised before any file moves.

The moves are atomic as a whole: a commit journal (``.pkm-commit.json``, naming
every file that moves and those it replaces) is put in place by one rename before
the first move and removed after the last. While it is there, pkm-kinematics'
readers refuse the files it names (:func:`pkm.util.files.read_bytes_bounded`), so a
URDF is never read beside a sidecar of another run; on an exception or a signal
(SIGINT, SIGTERM, SIGHUP) the moves are undone at once, and after a SIGKILL the
next run into the folder rolls them back first (:func:`recover`): the folder then
holds the earlier outputs exactly and the run goes on without ``--force``. Staging
folders (``.partial-*``) left by a killed run are recognised by the marker inside
them (the pid of their process) and removed once that process is gone.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import secrets
import shutil
import signal
import stat
from contextlib import contextmanager
from pathlib import Path

from pkm.errors import PkmError
from pkm.util.files import JOURNAL, read_bytes_bounded
from pkm.util.interrupts import raise_if_pending

__all__ = ["JOURNAL", "MANIFEST", "recover", "staged_output"]

#: Name of the manifest of files written by pkm-kinematics in an output folder.
MANIFEST = ".pkm-outputs.json"

_MAX_NAME = 200  # longest output file name shown in a message
_MARK = ".pkm-staging"  # inside a staging folder of ours: the pid of the process that made it
_JOURNAL_TMP = ".pkm-commit.tmp"
try:  # test-only hook (see _hook)
    _STOP_AT = int(os.environ.get("PKM_TEST_COMMIT_STOP", "0"))
except ValueError:
    _STOP_AT = 0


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
        or n in (".", "..", MANIFEST, JOURNAL, _MARK, _JOURNAL_TMP)
        or "/" in n
        or "\0" in n
        or os.sep in n
        or n.startswith(".partial-")
    ) or len(n.encode("utf-8", "surrogatepass")) > 255:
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
    recover(out)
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
    held: list[Path] = []  # the stage's name, kept before it exists (a signal may come at any point)
    done = False
    try:
        try:
            stage = _new_stage(out, ".partial-", held)
        except OSError as exc:
            raise _oserror(out, exc) from None
        try:
            yield stage
        except OSError as exc:
            raise _oserror(out, exc) from None
        names = list(names_first)
        names += sorted(p.name for p in stage.iterdir() if p.name not in names and p.name != _MARK)
        for n in names:
            _check_name(n)
            if not (stage / n).is_file() or (stage / n).is_symlink():
                raise PkmError(f"output '{_short(n)}' is not a file")
        manifest = _read_manifest(out)
        for n in names:
            why = _blocker(out, n, manifest, force)
            if why:
                raise _refusal(why)
        raise_if_pending()  # a signal whose exception Python swallowed: no commit
        try:
            _commit(out, stage, names, manifest)
        except OSError as exc:
            raise _oserror(out, exc) from None
        done = True
    finally:
        _drop_stages(held)
        if not done:
            for d in created:
                try:
                    d.rmdir()
                except OSError:
                    break


def _pid_alive(pid) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _ours(d: Path) -> int | None:
    """The pid recorded in a staging folder of ours (None: not one of ours)."""
    try:
        st = os.lstat(d / _MARK)
        if not stat.S_ISREG(st.st_mode) or st.st_size > 100:
            return None
        return int((d / _MARK).read_text(encoding="ascii").strip() or "0")
    except (OSError, ValueError):
        return None


def _new_stage(out: Path, prefix: str, held: list) -> Path:
    """Make a staging folder of ours (``prefix`` and a random name, our marker inside). Its
    path is appended to ``held`` *before* the folder exists, so that a signal's exception
    raised anywhere in here (in any thread of the process, a signal is handled in the main
    one at once) leaves the caller a name to clean up (:func:`_drop_stages`)."""
    while True:
        d = out / f"{prefix}{secrets.token_hex(4)}"
        held.append(d)
        try:
            os.mkdir(d, 0o700)
        except FileExistsError:
            held.remove(d)  # somebody else's: never ours to remove
            continue
        _put_mark(d)
        return d


def _put_mark(d: Path) -> None:
    """Write our marker (this process's pid) into the new staging folder ``d``."""
    (d / _MARK).write_text(str(os.getpid()), encoding="ascii")


def _unmarked(d: Path) -> bool:
    """Whether ``d`` is a folder made but not yet marked: empty, or holding only an empty
    marker (a signal between the marker's creation and its write)."""
    if not d.is_dir() or d.is_symlink():
        return False
    entries = list(d.iterdir())
    if not entries:
        return True
    if [e.name for e in entries] != [_MARK]:
        return False
    st = os.lstat(d / _MARK)
    return stat.S_ISREG(st.st_mode) and st.st_size == 0


def _drop_stages(held: list) -> None:
    """Remove the staging folders named in ``held`` that this process made: its marker, or
    not marked yet (interrupted between the mkdir and the marker's write: then the folder is
    empty or holds an empty marker).

    A second signal's exception raised in here (Ctrl-C pressed twice) does not cut the
    cleanup short: the folder is removed again and the first such exception is raised
    when all are gone."""
    pending: BaseException | None = None
    for d in held:
        for _ in range(3):
            try:
                _drop_stage(d)
                break
            except BaseException as exc:  # noqa: BLE001 - re-raised below
                pending = pending or exc
    if pending is not None:
        raise pending


def _drop_stage(d: Path) -> None:
    """Remove ``d`` if this process made it (:func:`_drop_stages`)."""
    try:
        mine = _ours(d) == os.getpid() or _unmarked(d)
    except OSError:
        return
    if mine:
        shutil.rmtree(d, ignore_errors=True)


def _rollback(out: Path, journal: dict) -> None:
    """Undo an unfinished commit described by its journal (idempotent: safe to repeat after
    a kill during an earlier rollback)."""
    stage = out / journal["stage"]
    backup = out / journal["backup"]
    before = set(journal.get("existed", []))
    for n in journal.get("names", []):
        if n != MANIFEST:
            _check_name(n)  # a journal names files of this folder only
        dest = out / n
        if n in before:
            if os.path.lexists(backup / n):
                os.replace(backup / n, dest)
        elif not os.path.lexists(stage / n) and os.path.lexists(dest):
            os.unlink(dest)


def _read_journal(out: Path) -> dict | None:
    j = out / JOURNAL
    if not os.path.lexists(j):
        return None
    try:
        d = json.loads(read_bytes_bounded(j, 1 << 20, "commit journal").decode("utf-8"))
    except (PkmError, ValueError):
        d = None
    ok = (
        isinstance(d, dict)
        and isinstance(d.get("stage"), str)
        and isinstance(d.get("backup"), str)
        and all(isinstance(d.get(k), list) and all(isinstance(n, str) for n in d[k]) for k in ("names", "existed"))
        and d["stage"].startswith(".partial-")
        and d["backup"].startswith(".partial-")
        and "/" not in d["stage"] + d["backup"]
    )
    if not ok:
        raise PkmError(
            f"output folder '{_short(out)}' holds a commit journal {JOURNAL} that pkm-kinematics cannot read; "
            "move it away"
        )
    return d


def recover(out) -> list[str]:
    """Clean up what an interrupted earlier run of pkm-kinematics left in ``out``.

    An unfinished commit (its journal :data:`~pkm.util.files.JOURNAL` is there and the
    process that wrote it is gone) is rolled back, so the folder holds the outputs of the
    run before exactly; staging folders of ours (``.partial-*`` holding our marker) whose
    process is gone are removed. Anything else is left alone.

    Returns:
        The names removed or restored (for messages and tests).

    Raises:
        PkmError: another pkm-kinematics process is writing to ``out`` right now, or the
            journal is unreadable.
    """
    out = Path(out)
    if not out.is_dir() or out.is_symlink():
        return []
    done = []
    journal = _read_journal(out)
    if journal is not None:
        if _pid_alive(journal.get("pid")) and journal.get("pid") != os.getpid():
            raise PkmError(f"another pkm-kinematics process (pid {journal['pid']}) is writing to '{_short(out)}'")
        try:
            _rollback(out, journal)
            os.unlink(out / JOURNAL)
        except OSError as exc:
            raise _oserror(out, exc) from None
        done.append(JOURNAL)
    try:
        entries = list(out.iterdir())
    except OSError:
        return done
    for d in entries:
        if not d.name.startswith(".partial-") or d.is_symlink() or not d.is_dir():
            continue
        pid = _ours(d)
        if pid is None or _pid_alive(pid):
            continue
        shutil.rmtree(d, ignore_errors=True)
        done.append(d.name)
    return done


def _hook(k: int) -> None:
    """Test-only: with ``PKM_TEST_COMMIT_STOP=k`` the process stops itself (SIGSTOP) before the
    k-th rename of the commit, so a test can signal it there (then SIGCONT)."""
    if _STOP_AT and k == _STOP_AT:
        os.kill(os.getpid(), signal.SIGSTOP)


def _commit(out: Path, stage: Path, names: list[str], manifest: dict[str, str]) -> None:
    """Move the staged files into ``out``; on any failure restore ``out`` exactly.

    Atomic as a whole for readers: a journal naming every file is put in place (one rename)
    before the first file moves and removed after the last; while it is there, readers
    (:func:`pkm.util.files.read_bytes_bounded`) refuse the files it names, and the next run
    rolls the folder back to its previous outputs (:func:`recover`) even after a SIGKILL.
    """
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
    held: list[Path] = []  # the backup's name, kept before it exists
    journal: dict = {}
    k = 0
    try:
        backup = _new_stage(out, ".partial-old-", held)
        order = [*names, MANIFEST]
        existed = [n for n in order if os.path.lexists(out / n)]
        journal = {
            "pid": os.getpid(),
            "stage": stage.name,
            "backup": backup.name,
            "names": order,
            "existed": existed,
        }
        (stage / _JOURNAL_TMP).write_text(json.dumps(journal), encoding="utf-8")
        k += 1
        _hook(k)
        os.replace(stage / _JOURNAL_TMP, out / JOURNAL)
        for n in order:
            dest = out / n
            if n in existed:
                k += 1
                _hook(k)
                os.replace(dest, backup / n)
            k += 1
            _hook(k)
            os.replace(stage / n, dest)
        k += 1
        _hook(k)
        os.unlink(out / JOURNAL)  # the commit point
    except BaseException:
        with _signals_held():
            if os.path.lexists(out / JOURNAL):
                try:
                    _rollback(out, journal)
                    os.unlink(out / JOURNAL)
                except OSError:
                    pass
        raise
    finally:
        _drop_stages(held)


@contextmanager
def _signals_held():
    """Block SIGINT/SIGTERM/SIGHUP while a rollback runs (a second signal must not cut it short)."""
    sigs = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (OSError, ValueError, AttributeError):
        old = None
    try:
        yield
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
