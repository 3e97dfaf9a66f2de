"""The live view: meshcat's server bound to the loopback address only.

:func:`start_server` runs the server in a child process (its ``LoopbackBridge`` passes
:data:`LOOPBACK` to both the ZeroMQ and the web socket) and connects a visualiser to it;
:func:`stop_server` ends it. The server also ends by itself when the process that started it
ends, however that ends (even by SIGKILL): its stdin is a pipe from that process, and it exits
when the pipe closes.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import subprocess
import sys
import threading
from typing import Any

from ftarm.viewer._meshcat import meshcat
from ftarm.viewer.errors import ViewerError

#: The only address the live server listens on.
LOOPBACK = "127.0.0.1"


_SERVER_CODE = f"""
import os, signal, sys, threading

# A signal mask is inherited across exec: make sure SIGTERM (from stop_server) gets through.
signal.pthread_sigmask(signal.SIG_UNBLOCK, {{signal.SIGTERM, signal.SIGINT}})
signal.signal(signal.SIGTERM, signal.SIG_DFL)

def _orphaned():
    # stdin is a pipe from ftarm: it ends when ftarm ends, however it ends (even SIGKILL).
    sys.stdin.buffer.read()
    os._exit(0)

threading.Thread(target=_orphaned, daemon=True).start()

from meshcat.servers.zmqserver import ZMQWebSocketBridge

class LoopbackBridge(ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kw: listen(port, address={LOOPBACK!r}, **kw)
        return app

bridge = LoopbackBridge(host={LOOPBACK!r})
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


def start_server(*, timeout: float = 30.0) -> Any:
    """Start meshcat's server bound to :data:`LOOPBACK` only and connect a visualiser to it.

    meshcat 0.3.2's own server binds its web port on every interface; this one passes the
    loopback address to both the ZeroMQ and the web socket, so nothing outside this machine
    can connect. Stop it with :func:`stop_server`.

    Args:
        timeout: Seconds to wait for the server to report its addresses.

    Returns:
        A :class:`meshcat.Visualizer`; ``viz.url()`` is the page to open, and
        ``viz.window.server_proc`` the server process.

    Raises:
        ViewerError: if the server does not start.
    """
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_CODE],
        stdin=subprocess.PIPE,  # never written: the server stops when it closes
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    urls: dict[str, str] = {}

    def read() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            line = raw.decode("utf-8", "replace").strip()
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url") and key not in urls:
                urls[key] = value
        # keep draining until the process ends, so that it never blocks on a full pipe

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    waited = 0.0
    while len(urls) < 2 and proc.poll() is None and waited < timeout:
        reader.join(0.05)
        waited += 0.05
    if len(urls) < 2:
        _terminate(proc)
        raise ViewerError("the meshcat server did not start; is meshcat installed with tornado?")
    with contextlib.redirect_stdout(io.StringIO()):
        viz = meshcat.Visualizer(zmq_url=urls["zmq_url"])
    viz.window.server_proc = proc
    atexit.register(_terminate, proc)
    return viz


def stop_server(viz: Any) -> None:
    """Stop the server that :func:`start_server` started for ``viz`` (no-op otherwise)."""
    window = viz.window
    socket = getattr(window, "zmq_socket", None)
    if socket is not None:
        socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        _terminate(proc)
        window.server_proc = None


def _terminate(proc: subprocess.Popen[bytes]) -> None:
    if proc.stdin is not None and not proc.stdin.closed:
        with contextlib.suppress(OSError):
            proc.stdin.close()
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
