"""Start and stop a loopback-only MeshCat server subprocess."""

from __future__ import annotations

import atexit
import os
import signal
import subprocess
import sys
import threading
import weakref

__all__ = ["MeshcatServer"]


class MeshcatServer:
    """A MeshCat server on 127.0.0.1, stopped by :meth:`close`, at exit, or when collected.

    The server process also dies with this process, whatever ends it (SIGHUP,
    SIGQUIT, SIGKILL...): it watches a pipe from this process (end of file = parent
    gone) and, when started from the main thread on Linux, has a parent-death
    signal (``PR_SET_PDEATHSIG``; not used from other threads, whose exit would
    fire it).

    Attributes:
        zmq_url: ZeroMQ address the visualizer connects to.
        web_url: Page to open in a browser (http://127.0.0.1:PORT/static/).
    """

    def __init__(self, timeout: float = 20.0):
        env = dict(os.environ)
        env["PKM_VIZ_PARENT"] = str(os.getpid())
        env["PKM_VIZ_PDEATHSIG"] = "1" if threading.current_thread() is threading.main_thread() else "0"
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "viz._server"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
        self.zmq_url = self.web_url = None
        try:
            for _ in range(50):
                line = self.proc.stdout.readline().decode().strip()
                if line.startswith("zmq_url="):
                    self.zmq_url = line.split("=", 1)[1]
                elif line.startswith("web_url="):
                    self.web_url = line.split("=", 1)[1]
                    break
                if not line and self.proc.poll() is not None:
                    break
        finally:
            if self.web_url is None:
                self.close()
        if self.web_url is None:
            raise RuntimeError("the MeshCat server did not start")
        self._finalizer = weakref.finalize(self, MeshcatServer._stop, self.proc)
        atexit.register(self._finalizer)

    @staticmethod
    def _stop(proc: subprocess.Popen) -> None:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                return
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for f in (proc.stdin, proc.stdout):
            if f:
                try:
                    f.close()
                except OSError:
                    pass

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self.proc.poll() is None

    def close(self) -> None:
        """Stop the server (idempotent)."""
        fin = getattr(self, "_finalizer", None)
        if fin is not None:
            fin()
        else:
            MeshcatServer._stop(self.proc)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
