"""The hostile-input corpus of issue 13 (tests/hostile): >= 800 distinct inputs, each run in a child
process (in batches; alone where a crash or a hang is the point) with a timeout and a memory limit.

Handled = a typed PkmError (API) or one line and status 2 (CLI; status 130 for Ctrl-C), within the
time and memory limits, every pre-existing file unchanged (nothing new after a failure), no process
left behind, and any configuration returned closes (checked through Pinocchio). One test per owner of
the code that must handle the cases, so a failure names who has to fix it; the runner itself is
checked on cases that are mishandled on purpose.
"""

import re

import pytest

from tests.hostile.corpus import counts, generate
from tests.hostile.run import run_corpus

OWNERS = ("reliability", "core-format", "core-numerics", "planning")
ISSUE_CATEGORIES = {
    "crash",
    "memory",
    "silent_wrong",
    "lost_files",
    "traceback",
    "plain_exception",
    "ignored_argument",
    "holds",
}


@pytest.fixture(scope="module")
def corpus():
    return generate()


@pytest.fixture(scope="module")
def results(corpus):
    return run_corpus(corpus)


def test_corpus_size_and_categories(corpus):
    assert len(corpus) >= 800
    assert len({c["id"] for c in corpus}) == len(corpus)
    c = counts(corpus)
    assert ISSUE_CATEGORIES <= set(c), set(c)
    assert all(n >= 1 for n in c.values())
    for cat in ("fuzz_urdf", "fuzz_sidecar", "fuzz_mjcf", "fuzz_gcode", "api_types", "cli_options"):
        assert c[cat] >= 50, (cat, c[cat])
    assert generate() == corpus  # deterministic


def test_readme_table_is_the_corpus(corpus):
    """tests/README.md counts the corpus by category and owner: the table there is the generated one
    (regenerate with ``python -m tests.hostile.table --write``), every category is described, and the
    owners are the ones handled below."""
    from tests.hostile import table

    assert table.readme_table() == table.table(corpus)
    assert set(counts(corpus)) <= set(table.CATEGORIES) and table.OWNERS == OWNERS
    rows = re.findall(r"^\| `(\w+)` \| [^|]+ \| (\d+) \| ([\d |]+) \|$", table.readme_table(), flags=re.M)
    assert {cat: int(n) for cat, n, _ in rows} == counts(corpus)
    for cat, n, split in rows:
        assert sum(int(x) for x in split.split("|")) == int(n), cat
    assert sum(int(n) for _, n, _ in rows) == len(corpus) >= 800


@pytest.mark.parametrize("owner", OWNERS)
def test_every_case_is_handled(corpus, results, owner):
    bad = [
        (c["id"], str(c.get("code") or c.get("argv") or c.get("script"))[:120], results[c["id"]]["why"][:200])
        for c in corpus
        if c["owner"] == owner and not results[c["id"]]["ok"]
    ]
    n = sum(c["owner"] == owner for c in corpus)
    assert not bad, f"{len(bad)} of {n} cases owned by {owner} mishandled:\n" + "\n".join(map(str, bad[:40]))


_SELF_CHECK = [
    # each must be recorded as mishandled, for the reason given
    ({"kind": "api", "code": "__import__('ctypes').string_at(0)", "isolate": True}, "process died"),
    ({"kind": "api", "code": "__import__('time').sleep(60)", "timeout": 1}, "hang"),
    ({"kind": "api", "code": "bytearray(16 << 30)"}, "MemoryError"),
    ({"kind": "api", "code": "int('x')"}, "plain ValueError"),
    (
        {"kind": "api", "code": "(W / 'keep.txt').write_text('changed')", "files": {"keep.txt": "k"}, "expect": "any"},
        "pre-existing file changed",
    ),
    ({"kind": "api", "code": "[(W / 'new.txt').write_text('x'), pkm.Design(length=-1)]"}, "left files"),
    (
        {"kind": "api", "code": "__import__('subprocess').Popen(['sleep', '30']) and None", "expect": "any"},
        "left behind",
    ),
    ({"kind": "api", "code": "pkm.Design()"}, "accepted"),
    ({"kind": "api", "code": "np.zeros(5)", "expect": "any", "check": "closes"}, "wrong answer"),
    ({"kind": "api", "code": "Q0 + 0.01", "expect": "any", "check": "closes"}, "does not close"),
    ({"kind": "api", "code": "pkm.PkmError('x' * 5000)"}, "accepted"),
    ({"kind": "api", "code": "exec('raise pkm.PkmError(\"x\" * 5000)')"}, "characters"),
    ({"kind": "cli", "argv": ["jacobian", "--case", "1"]}, "accepted (status 0)"),
    ({"kind": "cli", "argv": ["--help"], "expect": "error"}, "accepted"),
]


def test_the_runner_catches_each_kind_of_mishandling():
    cases = []
    for i, (c, _) in enumerate(_SELF_CHECK):
        cases.append(
            {
                "cat": "self",
                "owner": "self",
                "expect": "error",
                "files": {},
                "timeout": 10,
                "isolate": False,
                **c,
                "id": f"self-{i}",
            }
        )
    cases.append(
        {
            "cat": "self",
            "owner": "self",
            "kind": "api",
            "expect": "error",
            "files": {},
            "timeout": 10,
            "isolate": False,
            "id": "self-good",
            "code": "pkm.Design(length=-1)",
        }
    )
    cases.append(
        {
            "cat": "self",
            "owner": "self",
            "kind": "api",
            "expect": "any",
            "files": {},
            "timeout": 10,
            "isolate": False,
            "id": "self-good-q",
            "code": "R.forward([0.8, 0.9, 0.1])",
            "check": "closes",
        }
    )
    res = run_corpus(cases, batch=50)
    for i, (_, why) in enumerate(_SELF_CHECK):
        r = res[f"self-{i}"]
        assert not r["ok"] and why in r["why"], (cases[i], r)
    assert res["self-good"]["ok"] and res["self-good-q"]["ok"], (res["self-good"], res["self-good-q"])
