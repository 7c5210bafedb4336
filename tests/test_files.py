"""pkm.util.files: every input is a regular file read with a byte bound (issue 21, items 1 and 5)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

import pkm
from pkm.errors import ClosureSpecError, PkmError
from pkm.planning.path_file import read_path
from pkm.util.files import JOURNAL, read_bytes_bounded, read_text_bounded

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def special(tmp_path):
    """A FIFO, a link to /dev/zero, a folder, a dangling link and a regular file."""
    os.mkfifo(tmp_path / "fifo")
    os.symlink("/dev/zero", tmp_path / "zero")
    (tmp_path / "dir").mkdir()
    os.symlink(tmp_path / "gone", tmp_path / "dangling")
    (tmp_path / "ok").write_text("a\r\nb\rc\n")
    return tmp_path


@pytest.mark.parametrize(
    "name, why",
    [("fifo", "FIFO"), ("zero", "device"), ("dir", "folder"), ("dangling", "dangling"), ("none", "no such file")],
)
def test_special_files_are_refused_naming_them(special, name, why):
    with pytest.raises(PkmError, match=why) as e:
        read_text_bounded(special / name, 1000, "thing")
    assert name in str(e.value)


def test_the_byte_bound_holds_whatever_stat_says(special):
    assert read_text_bounded(special / "ok", 100, "thing") == "a\nb\nc\n"  # universal newlines
    with pytest.raises(PkmError, match="larger than 3 bytes"):
        read_bytes_bounded(special / "ok", 3, "thing")
    with pytest.raises(ClosureSpecError):
        read_bytes_bounded(special / "fifo", 3, "thing", ClosureSpecError)


def test_not_utf8_is_refused(tmp_path):
    (tmp_path / "b").write_bytes(b"\xff\xfe")
    with pytest.raises(PkmError, match="not UTF-8"):
        read_text_bounded(tmp_path / "b", 100, "thing")


@pytest.mark.parametrize("name", ["fifo", "zero", "dir", "dangling"])
def test_every_reader_refuses_special_files(special, name):
    """Sidecars, tool paths (G-code and descriptions), URDF text: never a hang or a MemoryError."""
    for suffix in (".yaml", ".nc", ".urdf"):
        os.symlink(special / name, special / f"{name}-link{suffix}")
    with pytest.raises(ClosureSpecError):
        pkm.parse_sidecar(str(special / f"{name}-link.yaml"))
    with pytest.raises(PkmError):
        read_path(special / f"{name}-link.nc")
    with pytest.raises(PkmError):
        read_path(special / f"{name}-link.yaml")
    with pytest.raises(PkmError):
        pkm.load(special / f"{name}-link.urdf")


@pytest.mark.parametrize("kind", ["fifo", "dangling", "dir"])
def test_a_sidecar_that_cannot_be_read_is_an_error_not_a_serial_robot(tmp_path, kind):
    shutil.copy(ROOT / "urdf" / "assisted_pkm.urdf", tmp_path / "a.urdf")
    side = tmp_path / "a.closures.yaml"
    if kind == "fifo":
        os.mkfifo(side)
    elif kind == "dangling":
        os.symlink(tmp_path / "gone.yaml", side)
    else:
        side.mkdir()
    with pytest.raises(ClosureSpecError, match="a.closures.yaml"):
        pkm.load(tmp_path / "a.urdf")


def test_a_folder_with_an_unfinished_commit_is_refused(tmp_path):
    """The journal of an interrupted write names the files in flux: readers refuse them."""
    shutil.copy(ROOT / "urdf" / "assisted_pkm.urdf", tmp_path / "assisted_pkm.urdf")
    shutil.copy(ROOT / "urdf" / "assisted_pkm.closures.yaml", tmp_path / "assisted_pkm.closures.yaml")
    assert pkm.load(tmp_path / "assisted_pkm.urdf").mobility == 3
    (tmp_path / JOURNAL).write_text(json.dumps({"names": ["assisted_pkm.closures.yaml"]}))
    with pytest.raises(PkmError, match="interrupted"):
        pkm.load(tmp_path / "assisted_pkm.urdf")
    (tmp_path / JOURNAL).write_text(json.dumps({"names": ["other.urdf"]}))
    assert pkm.load(tmp_path / "assisted_pkm.urdf").mobility == 3


def test_the_limits_page_states_the_code_s_limits():
    """docs/limits.md: every row's value is the constant it names (the page cannot go stale)."""
    import importlib
    import re

    text = (ROOT / "docs" / "limits.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| [^|]+ \| (\d+)[^|]* \| `([\w.]+)` \|$", text, re.M)
    assert len(rows) >= 15
    for value, name in rows:
        mod, attr = name.rsplit(".", 1)
        assert getattr(importlib.import_module(mod), attr) == int(value), name
    from pkm.cli.main import EXIT_ERROR, EXIT_INTERNAL

    assert (EXIT_ERROR, EXIT_INTERNAL) == (2, 1)
    for status in ("| 2 |", "| 130 |", "| 143 |", "| 129 |", "| 1 |"):
        assert status in text
