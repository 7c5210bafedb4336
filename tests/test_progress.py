"""The progress bar: one line per step off a terminal, a redrawn bar on one."""

import io

from pkm.util.progress import Progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_lines_when_not_a_terminal():
    out = io.StringIO()
    p = Progress(3, stream=out)
    for k in range(3):
        p.step(f"step {k}")
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and lines[-1].startswith("[" + "#" * 30 + "] 3/3") and "step 2" in lines[-1]


def test_redrawn_on_a_terminal_and_silent_when_disabled():
    out = _Tty()
    p = Progress(2, stream=out)
    p.step("a")
    p.step("b")
    text = out.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n")
    quiet = io.StringIO()
    Progress(2, stream=quiet, enabled=False).step("x")
    assert quiet.getvalue() == ""
