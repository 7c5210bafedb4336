"""Reading tool-path files: YAML 1.2 numbers, bounded aliases and nesting, G-code files."""

import json
import warnings

import pytest

from pkm.errors import PkmError, PkmWarning
from pkm.planning import path_file
from pkm.planning.path_file import load_yaml, read_path

# 9 levels of 9 aliases each: 9**9 (387 million) strings once expanded, from about 440 bytes
BOMB = (
    "a: &a [lol,lol,lol,lol,lol,lol,lol,lol,lol]\n"
    + "".join(f"{n}: &{n} [{', '.join(['*' + p] * 9)}]\n" for p, n in zip("abcdefgh", "bcdefghi", strict=True))
    + "polyline: *i\n"
)


def test_yaml_12_floats():
    assert load_yaml("feed: 1e-2\nx: -3E+2\ny: .5e1\nz: 1.5\nn: 3") == {
        "feed": 0.01,
        "x": -300.0,
        "y": 5.0,
        "z": 1.5,
        "n": 3,
    }
    assert load_yaml("a: '1e-2'")["a"] == "1e-2"  # quoted stays a string


def test_alias_bomb_is_refused_before_expansion(tmp_path):
    assert 400 <= len(BOMB) <= 600
    f = tmp_path / "bomb.yaml"
    f.write_text(BOMB)
    with pytest.raises(PkmError) as e:
        read_path(f)
    msg = str(e.value)
    assert "bomb.yaml" in msg and ("aliases" in msg) and len(msg) < 200


def test_few_aliases_are_fine():
    doc = load_yaml("p: &p [0.0, 0.3]\npolyline: [*p, [0.1, 0.3], *p]\n")
    assert doc["polyline"] == [[0.0, 0.3], [0.1, 0.3], [0.0, 0.3]]


def test_expanded_size_is_bounded(monkeypatch):
    monkeypatch.setattr(path_file, "MAX_ALIASES", 10**6)
    with pytest.raises(PkmError, match="once aliases are expanded"):
        load_yaml(BOMB)


@pytest.mark.parametrize(
    "text",
    [
        "[" * 100_000 + "]" * 100_000,
        "a:\n" + "".join(" " * i + "- \n" for i in range(1, 200)),
        json.dumps({"polyline": [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[0]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]}),
    ],
)
def test_deep_nesting_is_refused(text):
    with pytest.raises(PkmError, match="nested deeper than 32"):
        load_yaml(text)


def test_recursive_alias_is_refused():
    with pytest.raises(PkmError, match="unfinished or unknown anchor"):
        load_yaml("a: &a [1, *a]")


def test_malformed_yaml_names_the_file(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("polyline: [[0, 0], [1, 0]\n")
    with pytest.raises(PkmError, match="p.yaml: malformed path description"):
        read_path(f)


def test_read_description_and_gcode(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("feed: 1e-2\npolyline:\n  - [0.0, 0.3]\n  - [0.1, 0.3]\n")
    p = read_path(f)
    assert p.segments[0].feed_m_s == 0.01 and p.length == pytest.approx(0.1)
    g = tmp_path / "p.nc"
    g.write_text("G21 G1 X10 Z-1 F600\n")
    with pytest.warns(PkmWarning, match="ignored 1 Z word"):
        assert read_path(g).length == pytest.approx(0.01)
    g.write_text("G1 X1 F100\nG18\n")
    with pytest.raises(PkmError, match=r"p.nc: line 2: unsupported word 'G18'"):
        read_path(g)


def test_bad_entry_in_a_file_is_named(tmp_path):
    f = tmp_path / "p.json"
    f.write_text('{"segments": [{"line": [[0, 0], [1, 0], [2, 0]]}]}')
    with pytest.raises(PkmError, match=r"p.json: segments\[0\].line must be two points"):
        read_path(f)


def test_unreadable_and_too_large(tmp_path, monkeypatch):
    with pytest.raises(PkmError, match="cannot read tool path"):
        read_path(tmp_path / "missing.nc")
    f = tmp_path / "bin.nc"
    f.write_bytes(b"\xff\xfe\x00G1")
    with pytest.raises(PkmError, match="cannot read tool path"):
        read_path(f)
    monkeypatch.setattr(path_file, "MAX_BYTES", 10)
    f.write_text("G1 X1 F100 (a comment that is long)\n")
    with pytest.raises(PkmError, match="more than the limit 10"):
        read_path(f)


def test_no_code_execution():
    with pytest.raises(PkmError):
        load_yaml("!!python/object/apply:os.system ['echo hi']")


def test_warnings_filter_is_respected(tmp_path):
    g = tmp_path / "p.nc"
    g.write_text("G1 X10 Z1 F600\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", PkmWarning)
        with pytest.raises(PkmWarning):
            read_path(g)


def test_yaml_numbers_are_yaml_1_2(tmp_path):
    """``1:30`` is YAML 1.1's sexagesimal 90, a string in YAML 1.2: refused as not a number."""
    from pkm.planning.path_file import load_yaml

    assert load_yaml("a: [1:30, 1e-2, 0x10, 3, .inf]") == {"a": ["1:30", 0.01, 16, 3, float("inf")]}
    p = tmp_path / "p.yaml"
    p.write_text("polyline: [[0, 0], [1:30, 0]]\n")
    with pytest.raises(PkmError, match="must be a number"):
        read_path(p)


def test_a_long_path_keeps_its_file_name_in_messages(tmp_path):
    """A path longer than the message's 80 characters keeps its end (the file name)."""
    d = tmp_path / ("deep_folder_" * 8)
    d.mkdir()
    f = d / "bomb.yaml"
    f.write_text(BOMB)
    assert len(str(f)) > 120
    with pytest.raises(PkmError) as e:
        read_path(f)
    msg = str(e.value)
    assert msg.startswith("...") and "bomb.yaml: more than" in msg and len(msg) < 200
