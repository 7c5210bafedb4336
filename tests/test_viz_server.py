"""Loopback MeshCat server life cycle, and `pkm-kinematics view` stopped by Ctrl-C / SIGTERM."""

import signal
import subprocess
import sys
import time

import pytest

from tests.procs import alive as _alive
from tests.procs import children as _children
from tests.procs import listening

viz = pytest.importorskip("viz")
pytest.importorskip("meshcat")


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
    p = subprocess.Popen(
        [sys.executable, "-m", "pkm.cli", "view", "--case", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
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


def _gone(pids, timeout=10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if not any(_alive(c) for c in pids):
            return True
        time.sleep(0.1)
    return False


def _listening_ports(pid: int) -> set[int]:
    """TCP ports in LISTEN state owned by pid (from /proc)."""
    return {port for _, port in listening(pid)}


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGQUIT, signal.SIGKILL])
def test_view_ended_by_any_signal_leaves_no_server(sig):
    p = subprocess.Popen(
        [sys.executable, "-m", "pkm.cli", "view", "--case", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    children = []
    try:
        line = p.stdout.readline()
        assert line.startswith("serving http://127.0.0.1:"), line + p.stderr.read()
        children = _children(p.pid)
        assert children
        assert any(_listening_ports(c) for c in children), "the server is not listening"
        p.send_signal(sig)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        p.stdout.close()
        p.stderr.close()
    assert _gone(children), f"the MeshCat server outlived the view command ended by {sig.name}"


_PARENT = """
import sys, threading
from viz.server import MeshcatServer
if sys.argv[1] == "thread":
    box = []
    t = threading.Thread(target=lambda: box.append(MeshcatServer()))
    t.start(); t.join()
    s = box[0]
else:
    s = MeshcatServer()
print(s.proc.pid, flush=True)
import time
time.sleep(600)
"""


@pytest.mark.parametrize("where", ["main", "thread"])
def test_server_dies_when_its_parent_is_killed(where):
    """SIGKILL leaves no handler to run: the server must notice by itself (parent-death signal or pipe)."""
    p = subprocess.Popen([sys.executable, "-c", _PARENT, where], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(p.stdout.readline())
        assert _alive(pid)
        if where == "thread":  # the thread that started it has ended: the server must still run
            time.sleep(1.0)
            assert _alive(pid), "the server died with the thread that started it"
        p.kill()
        p.wait(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        p.stdout.close()
    assert _gone([pid]), "the MeshCat server outlived its killed parent"
