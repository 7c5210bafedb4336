"""Loopback MeshCat server life cycle, and `pkm-kinematics view` stopped by Ctrl-C / SIGTERM."""

import os
import signal
import subprocess
import sys
import time

import pytest

viz = pytest.importorskip("viz")
pytest.importorskip("meshcat")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not alive
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError):
                continue
            if int(fields[1]) == pid:
                out.append(int(d))
    return out


def test_start_close_idempotent():
    s = viz.MeshcatServer()
    assert s.running and s.web_url.startswith("http://127.0.0.1:") and s.zmq_url.startswith("tcp://127.0.0.1:")
    pid = s.proc.pid
    s.close()
    s.close()
    assert not s.running and not _alive(pid)


def test_context_manager():
    with viz.MeshcatServer() as s:
        pid = s.proc.pid
        assert _alive(pid)
    assert not _alive(pid)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_view_serves_until_interrupted_and_leaves_no_process(sig):
    p = subprocess.Popen([sys.executable, "-m", "pkm.cli", "view", "--case", "1"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
        assert line.startswith("serving http://127.0.0.1:"), line + p.stderr.read()
        children = _children(p.pid)
        assert children, "no MeshCat server process found under the view command"
        time.sleep(0.5)
        p.send_signal(sig)
        assert p.wait(timeout=30) == 0
    finally:
        if p.poll() is None:
            p.kill()
        p.stdout.close()
        p.stderr.close()
    for c in children:
        assert not _alive(c), "the MeshCat server outlived the view command"
