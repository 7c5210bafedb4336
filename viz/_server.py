"""MeshCat server bound to the loopback interface only (run as a subprocess).

meshcat 0.3.2's own server listens for HTTP on all interfaces; this entry point
forces tornado's ``listen`` to 127.0.0.1 before starting the same bridge, and
prints ``zmq_url=...`` and ``web_url=...`` like the original.
"""

from __future__ import annotations

import warnings


def main() -> None:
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
