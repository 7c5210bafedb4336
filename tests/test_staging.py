"""All-or-nothing output folders."""

import pytest

from pkm import PkmError
from pkm.util.staging import staged_output


def test_files_appear_only_on_success(tmp_path):
    with staged_output(tmp_path / "o", ["b.txt", "a.txt"]) as stage:
        (stage / "a.txt").write_text("a")
        (stage / "b.txt").write_text("b")
        (stage / "c.txt").write_text("c")
        assert not (tmp_path / "o" / "a.txt").exists()
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["a.txt", "b.txt", "c.txt"]


def test_nothing_left_on_failure(tmp_path):
    with pytest.raises(RuntimeError):
        with staged_output(tmp_path, ["a.txt"]) as stage:
            (stage / "a.txt").write_text("a")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_unwritable(tmp_path):
    f = tmp_path / "f"
    f.write_text("")
    with pytest.raises(PkmError, match="cannot write to output folder"):
        with staged_output(f / "sub"):
            pass
