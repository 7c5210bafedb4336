"""The progress bar: a tqdm bar on a terminal, nothing off a terminal or when disabled."""

import io
import threading

import pytest

from pkm.util.progress import Progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_tqdm_bar_on_a_terminal_finished_by_the_last_step():
    out = _Tty()
    p = Progress(3, stream=out)
    for k in range(3):
        p.step(f"step {k}")
    text = out.getvalue()
    assert "\r" in text and "3/3" in text and "100%" in text and "step 2" in text
    assert text.endswith("\n")  # the last step finishes the line
    p.step("extra")  # after the end: no error, nothing more drawn
    assert out.getvalue() == text


def test_silent_off_a_terminal_and_when_disabled():
    pipe = io.StringIO()
    p = Progress(2, stream=pipe)
    p.step("a")
    p.step("b")
    assert pipe.getvalue() == "" and p.done == 2
    tty = _Tty()
    q = Progress(2, stream=tty, enabled=False)
    q.step("x")
    assert tty.getvalue() == "" and q.done == 1


def test_closed_on_error_and_leaves_no_thread():
    before = threading.active_count()
    out = _Tty()
    with pytest.raises(RuntimeError):
        with Progress(5, stream=out) as p:
            p.step("one")
            raise RuntimeError("boom")
    assert out.getvalue().endswith("\n") and "1/5" in out.getvalue()
    assert threading.active_count() == before


def test_long_labels_are_truncated():
    out = _Tty()
    Progress(1, stream=out).step("x" * 10_000)
    assert "x" * 60 in out.getvalue() and "x" * 61 not in out.getvalue()
