"""MeshCat server bound to the loopback interface only (run as a subprocess).

meshcat 0.3.2's own server listens for HTTP on all interfaces; this entry point
forces tornado's ``listen`` to 127.0.0.1 before starting the same bridge, and
prints ``zmq_url=...`` and ``web_url=...`` like the original.

The server dies with the process that started it, whatever ends that process
(even SIGKILL): on Linux it asks for a parent-death signal (``prctl
PR_SET_PDEATHSIG``) when ``PKM_VIZ_PDEATHSIG=1``, and in every case it watches its
stdin, a pipe whose only writer is the parent: end of file means the parent is gone.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import warnings


def _die_with_parent() -> None:
    parent = int(os.environ.get("PKM_VIZ_PARENT", "0") or 0)
    if os.environ.get("PKM_VIZ_PDEATHSIG") == "1" and sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if parent and os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(0)

    def watch() -> None:
        try:
            while sys.stdin.buffer.read(4096):
                pass
        except (OSError, ValueError):
            pass
        os._exit(0)  # end of file: the parent is gone (or closed us)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def main() -> None:
    _die_with_parent()
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    import tornado.web

    original = tornado.web.Application.listen

    def listen(self, port, address="127.0.0.1", **kwargs):
        return original(self, port, address="127.0.0.1", **kwargs)

    tornado.web.Application.listen = listen
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    bridge = ZMQWebSocketBridge(host="127.0.0.1")
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
