"""All-or-nothing output folders: manifest of our own files, refusal to replace the user's,
rollback on failure (full disk, Ctrl-C, blocked names)."""

import errno
import hashlib
import json
import os
import shutil
from pathlib import Path

import pytest

from pkm import PkmError
from pkm.util import staging
from pkm.util.staging import MANIFEST, staged_output


def _tree(d):
    """{relative path: sha256 or 'dir'} of everything under d."""
    out = {}
    for root, dirs, files in os.walk(d):
        for n in dirs:
            out[os.path.relpath(os.path.join(root, n), d)] = "dir"
        for n in files:
            p = os.path.join(root, n)
            out[os.path.relpath(p, d)] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
    return out


def _write(out, files, **kw):
    with staged_output(out, list(files), **kw) as stage:
        for n, text in files.items():
            (stage / n).write_text(text)


def test_files_appear_only_on_success(tmp_path):
    with staged_output(tmp_path / "o", ["b.txt", "a.txt"]) as stage:
        (stage / "a.txt").write_text("a")
        (stage / "b.txt").write_text("b")
        (stage / "c.txt").write_text("c")
        assert not (tmp_path / "o" / "a.txt").exists()
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [MANIFEST, "a.txt", "b.txt", "c.txt"]
    m = json.loads((tmp_path / "o" / MANIFEST).read_text())["files"]
    assert m["a.txt"] == hashlib.sha256(b"a").hexdigest()  # independent hash of the content written


def test_nothing_left_on_failure_and_created_folder_removed(tmp_path):
    with pytest.raises(RuntimeError):
        with staged_output(tmp_path / "new" / "deep", ["a.txt"]) as stage:
            (stage / "a.txt").write_text("a")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_unwritable(tmp_path):
    f = tmp_path / "f"
    f.write_text("")
    with pytest.raises(PkmError, match="output folder"):
        with staged_output(f / "sub"):
            pass
    with pytest.raises(PkmError, match="not a folder"):
        with staged_output(f):
            pass


@pytest.mark.parametrize("bad", ["", "   ", None, 5, b"x"])
def test_empty_or_non_path_out_refused(bad):
    with pytest.raises(PkmError, match="output folder"):
        with staged_output(bad):
            pass


def test_user_file_is_never_replaced_without_force(tmp_path):
    (tmp_path / "a.txt").write_text("mine")
    before = _tree(tmp_path)
    with pytest.raises(PkmError, match=r"a\.txt.*not written by pkm-kinematics.*--force"):
        _write(tmp_path, {"b.txt": "b", "a.txt": "new"})
    assert _tree(tmp_path) == before
    _write(tmp_path, {"b.txt": "b", "a.txt": "new"}, force=True)
    assert (tmp_path / "a.txt").read_text() == "new"


def test_own_files_replaced_silently_unless_changed(tmp_path):
    _write(tmp_path, {"a.txt": "1", "b.txt": "1"})
    _write(tmp_path, {"a.txt": "2", "b.txt": "2"})  # our own, unchanged: fine
    assert (tmp_path / "a.txt").read_text() == "2"
    (tmp_path / "b.txt").write_text("edited by the user")
    before = _tree(tmp_path)
    with pytest.raises(PkmError, match=r"b\.txt"):
        _write(tmp_path, {"a.txt": "3", "b.txt": "3"})
    assert _tree(tmp_path) == before


def test_manifest_keeps_entries_of_other_runs(tmp_path):
    _write(tmp_path, {"x.csv": "x"})
    _write(tmp_path, {"y.csv": "y"})
    _write(tmp_path, {"x.csv": "x2", "y.csv": "y2"})  # both ours
    m = json.loads((tmp_path / MANIFEST).read_text())["files"]
    assert set(m) == {"x.csv", "y.csv"}


def test_forged_or_broken_manifest_grants_nothing(tmp_path):
    (tmp_path / "a.txt").write_text("mine")
    for text in ["{", "[]", json.dumps({"files": {"a.txt": "0" * 64}}), json.dumps({"files": 5})]:
        (tmp_path / MANIFEST).write_text(text)
        with pytest.raises(PkmError, match=r"a\.txt"):
            _write(tmp_path, {"a.txt": "new"})
        assert (tmp_path / "a.txt").read_text() == "mine"


def test_folder_in_the_way_is_refused_early_even_with_force(tmp_path):
    (tmp_path / "package.xml").mkdir()
    (tmp_path / "package.xml" / "keep").write_text("k")
    before = _tree(tmp_path)
    ran = []
    for force in (False, True):
        with pytest.raises(PkmError, match=r"package\.xml.*is a folder") as e:
            with staged_output(tmp_path, ["a.urdf", "package.xml"], force=force) as stage:
                ran.append(1)
                (stage / "a.urdf").write_text("u")
        assert "use --force" not in str(e.value) and "move it away" in str(e.value)  # --force would not help
    assert ran == [] and _tree(tmp_path) == before


def test_symlink_not_followed(tmp_path):
    target = tmp_path / "target.txt"
    target.write_text("precious")
    (tmp_path / "o").mkdir()
    os.symlink(target, tmp_path / "o" / "a.txt")
    with pytest.raises(PkmError, match="symbolic link"):
        _write(tmp_path / "o", {"a.txt": "new"})
    _write(tmp_path / "o", {"a.txt": "new"}, force=True)  # replaces the link, not its target
    assert target.read_text() == "precious" and not (tmp_path / "o" / "a.txt").is_symlink()


@pytest.mark.parametrize("name", ["../x", "a/b", "", ".", MANIFEST, 5])
def test_bad_names(tmp_path, name):
    with pytest.raises(PkmError, match="invalid output file name"):
        with staged_output(tmp_path, [name]):
            pass
    assert list(tmp_path.iterdir()) == []


def test_full_disk_while_writing_changes_nothing(tmp_path):
    _write(tmp_path, {"a.txt": "1"})
    before = _tree(tmp_path)
    with pytest.raises(PkmError, match="no space left"):
        with staged_output(tmp_path, ["a.txt"]) as stage:
            (stage / "a.txt").write_text("2")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("fail_at", [1, 2, 3, 4])
def test_failure_during_commit_restores_everything(tmp_path, monkeypatch, fail_at):
    _write(tmp_path, {"a.txt": "1", "b.txt": "1"})
    (tmp_path / "user.txt").write_text("u")
    before = _tree(tmp_path)
    real, calls = os.replace, []

    def replace(src, dst):
        calls.append(1)
        if len(calls) == fail_at:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(staging.os, "replace", replace)
    with pytest.raises(PkmError, match="no space left"):
        _write(tmp_path, {"a.txt": "2", "b.txt": "2", "c.txt": "2"})
    monkeypatch.undo()
    assert _tree(tmp_path) == before


def test_ctrl_c_during_commit_restores_everything(tmp_path, monkeypatch):
    _write(tmp_path, {"a.txt": "1"})
    before = _tree(tmp_path)
    real, calls = os.replace, []

    def replace(src, dst):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(src, dst)

    monkeypatch.setattr(staging.os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        _write(tmp_path, {"a.txt": "2", "b.txt": "2"})
    monkeypatch.undo()
    assert _tree(tmp_path) == before


class _Ended(Exception):
    pass


@pytest.mark.parametrize("prefix", [".partial-", ".partial-old-"])
def test_a_signal_while_a_staging_folder_is_made_leaves_nothing(tmp_path, monkeypatch, prefix):
    """SIGTERM delivered right after a staging folder (the run's stage, or the commit's backup)
    is created, before the maker returns: the handler's exception (the CLI raises one) still
    removes it, because its name is kept before the folder exists (a signal to a process with
    threads is handled in the main thread at once, wherever it is). The run once left
    ``.partial-*/.pkm-staging`` behind."""
    import signal

    real = staging._new_stage
    armed = []

    def made_then_signalled(out, p, *held):
        d = real(out, p, *held)
        if p == prefix and armed:
            os.kill(os.getpid(), signal.SIGTERM)
        return d

    def handler(signum, frame):
        raise _Ended(signum)

    old = signal.signal(signal.SIGTERM, handler)
    try:
        monkeypatch.setattr(staging, "_new_stage", made_then_signalled)
        out = tmp_path / "o"
        out.mkdir()
        (out / "mine.txt").write_text("mine")
        if prefix == ".partial-old-":  # the backup is made at the commit: an earlier run's file to replace
            with staged_output(out, ["a.txt"]) as stage:
                (stage / "a.txt").write_text("old")
        before = sorted(p.name for p in out.iterdir())
        armed.append(True)
        with pytest.raises(_Ended):
            with staged_output(out, ["a.txt"]) as stage:
                (stage / "a.txt").write_text("new")
    finally:
        signal.signal(signal.SIGTERM, old)
    assert sorted(p.name for p in out.iterdir()) == before
    assert not list(out.glob(".partial-*"))


@pytest.mark.parametrize("prefix", [".partial-", ".partial-old-"])
def test_a_signal_while_the_marker_is_written_leaves_nothing(tmp_path, monkeypatch, prefix):
    """The signal comes after the marker file is created and before its pid is written (the
    hostile Ctrl-C / SIGTERM cases of `reproduce` signal as soon as the staging folder holds a
    file, and once left ``.partial-*/.pkm-staging`` behind, its marker empty): the folder,
    holding only an empty marker, is still removed."""
    real = staging._put_mark
    armed = []

    def created_then_signalled(d):
        if armed and d.name.startswith(".partial-old-") == (prefix == ".partial-old-"):
            (d / ".pkm-staging").touch()
            raise _Ended("between the marker's creation and its write")
        real(d)

    monkeypatch.setattr(staging, "_put_mark", created_then_signalled)
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("mine")
    if prefix == ".partial-old-":
        with staged_output(out, ["a.txt"]) as stage:
            (stage / "a.txt").write_text("old")
    before = {p.name: p.read_text() for p in out.iterdir()}
    armed.append(True)
    with pytest.raises(_Ended):
        with staged_output(out, ["a.txt"]) as stage:
            (stage / "a.txt").write_text("new")
    assert {p.name: p.read_text() for p in out.iterdir()} == before
    assert not list(out.glob(".partial-*"))


def test_a_folder_of_someone_else_named_in_held_is_kept(tmp_path):
    """Only an empty folder, or one holding nothing but an empty marker, counts as ours unmarked:
    a folder with any other content (or a marker with another pid) is left alone."""
    a = tmp_path / ".partial-a"
    a.mkdir()
    (a / ".pkm-staging").write_text("")
    (a / "x").write_text("theirs")
    b = tmp_path / ".partial-b"
    b.mkdir()
    (b / ".pkm-staging").write_text("1")
    c = tmp_path / ".partial-c"
    c.mkdir()
    (c / ".pkm-staging").write_text("")
    staging._drop_stages([a, b, c])
    assert a.is_dir() and b.is_dir() and not c.exists()


def test_a_second_signal_during_the_cleanup_does_not_cut_it_short(tmp_path, monkeypatch):
    """Ctrl-C pressed twice: the second KeyboardInterrupt comes while the staging folder is
    being removed; the folder is still removed and the interrupt still raised."""
    real = shutil.rmtree
    hits = []

    def interrupted_once(path, *a, **kw):
        if not hits:
            hits.append(path)
            (Path(path) / "a.txt").unlink()  # part of the folder removed, then the signal
            raise KeyboardInterrupt
        real(path, *a, **kw)

    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("mine")
    monkeypatch.setattr(staging.shutil, "rmtree", interrupted_once)
    with pytest.raises(KeyboardInterrupt):
        with staged_output(out, ["a.txt"]) as stage:
            (stage / "a.txt").write_text("new")
            raise KeyboardInterrupt
    monkeypatch.undo()
    assert hits and sorted(p.name for p in out.iterdir()) == ["mine.txt"]
