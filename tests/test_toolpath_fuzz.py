"""Mutated G-code programs and path descriptions: a path with finite geometry, or a bounded PkmError; nothing else."""

import copy
import math
import random
import warnings
from pathlib import Path

import pytest

from pkm.errors import PkmError, PkmWarning
from pkm.planning.path_file import load_yaml
from pkm.planning.toolpath import ToolPath, from_description, parse_gcode

CAM = Path(__file__).parent / "data" / "cam"
PROGRAMS = [(CAM / n).read_text() for n in ("fanuc_contour.nc", "inch_pocket.nc", "mm_circles.nc")]
CHARS = "GXYZIJRFNMOTSH%();.-+0123456789 \n\t@e"
HOSTILE = [
    None,
    "abc",
    "1e-2",
    "-1e-2",
    float("inf"),
    float("nan"),
    -1,
    0,
    [],
    {},
    [1, 2, 3],
    True,
    10**400,
    "1e999",
    [[[[0]]]],
    "x" * 5000,
    list(range(10**4)),
    {"a": 1},
    1e308,
    -1e308,
]
N_GCODE, N_DESC = 400, 400


def _mutate_gcode(rng: random.Random, text: str) -> str:
    lines = text.splitlines()
    for _ in range(rng.randint(1, 3)):
        op = rng.randrange(7)
        k = rng.randrange(len(lines))
        line = lines[k]
        if op == 0 and line:
            i = rng.randrange(len(line))
            lines[k] = line[:i] + line[i + 1 :]
        elif op == 1:
            i = rng.randrange(len(line) + 1)
            lines[k] = line[:i] + rng.choice(CHARS) + line[i:]
        elif op == 2:
            lines.insert(k, line)
        elif op == 3:
            lines[k] = line + " X" + rng.choice(["1" + "0" * 400, "-0", ".", "1e5", "99999999999"])
        elif op == 4:
            j = rng.randrange(len(lines))
            lines[k], lines[j] = lines[j], lines[k]
        elif op == 5:
            lines = lines[:k]
        else:
            lines[k] = rng.choice(
                [
                    "G2 X1 Y1 R0",
                    "G3 I0 J0",
                    "G2 X5 Y5 I1 R2",
                    "G91 G2 X1 Y0 I0.5",
                    "G18",
                    "G41 D1",
                    "G81 Z-1 R1",
                    "G55",
                    "G20",
                    "G91",
                    "M98",
                    "Z" * 3,
                    "(",
                    ")",
                ]
            )
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


def _leaves(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, path + (i,))
    yield path


def _set(obj, path, value):
    if not path:
        return value
    cur = obj
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return obj


def _base_desc():
    return {
        "feed": 0.02,
        "segments": [
            {"line": [[0.0, 0.3], [0.1, 0.3]]},
            {"arc": {"center": [0.1, 0.35], "radius": 0.05, "start": -math.pi / 2, "end": 0.0, "ccw": True}},
            {"circle": {"center": [0.0, 0.4], "radius": 0.02}, "feed": 0.01},
        ],
    }


def _check(result_or_exc):
    if isinstance(result_or_exc, Exception):
        assert isinstance(result_or_exc, PkmError), repr(result_or_exc)[:300]
        assert len(str(result_or_exc)) < 300
    else:
        assert isinstance(result_or_exc, ToolPath)
        for s in result_or_exc.segments:
            assert all(math.isfinite(v) for v in (*s.start, *s.end, *(s.center or ())))
            assert math.isfinite(s.length) and s.length > 0
            assert s.feed_m_s is None or (math.isfinite(s.feed_m_s) and s.feed_m_s > 0)


def _call(f, *a):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PkmWarning)
            return f(*a)
    except Exception as exc:  # noqa: BLE001 - the test classifies it
        return exc


@pytest.mark.parametrize("chunk", range(4))
def test_mutated_gcode(chunk):
    rng = random.Random(1000 + chunk)
    seen = set()
    for _ in range(N_GCODE // 4):
        text = _mutate_gcode(rng, rng.choice(PROGRAMS))
        seen.add(text)
        _check(_call(parse_gcode, text))
    assert len(seen) > N_GCODE // 8  # mostly distinct inputs


@pytest.mark.parametrize("chunk", range(4))
def test_mutated_descriptions(chunk):
    rng = random.Random(2000 + chunk)
    for _ in range(N_DESC // 4):
        d = _base_desc()
        for _ in range(rng.randint(1, 2)):
            paths = list(_leaves(d)) if isinstance(d, (dict, list)) else [()]
            d = _set(d, rng.choice(paths), copy.deepcopy(rng.choice(HOSTILE)))
        _check(_call(from_description, d))


@pytest.mark.parametrize("chunk", range(2))
def test_mutated_yaml_text(chunk):
    rng = random.Random(3000 + chunk)
    base = (
        "feed: 1e-2\nsegments:\n  - line: [[0.0, 0.3], [0.1, 0.3]]\n"
        "  - arc: {center: [0.1, 0.35], radius: 0.05, start: -1.5707963, end: 0}\n"
        "  - circle: {center: &c [0.0, 0.4], radius: .inf}\n  - circle: {center: *c, radius: 0.01}\n"
    )
    for _ in range(100):
        t = list(base)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(t))
            t[i] = rng.choice("[]{}:,&*-!'\" \n0123456789.e")
        _check(_call(lambda s: from_description(load_yaml(s)), "".join(t)))
