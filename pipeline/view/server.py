"""meshcat's ZMQ/websocket server in a subprocess of ours (:class:`MeshcatServer`).

The subprocess dies with us: it watches our pid (and its own parent) and exits when we are
gone — after SIGKILL too, when no ``close()`` can run — and ignores the terminal's Ctrl-C,
which is ours to handle (``close()`` then stops it).

Ours to start and stop: meshcat 0.3.2's ``Visualizer.close()`` calls a ``close`` that
``ViewerWindow`` does not have, so it raises ``AttributeError`` and leaves the server
subprocess running until interpreter exit, its stdout/stderr pipes unread.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
import warnings

with warnings.catch_warnings():  # meshcat imports zmq.eventloop.ioloop (deprecated)
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import zmq
    from meshcat.visualizer import ViewerWindow

from wheelchair_twin.twin.errors import InputError

_SERVER = r"""
import os, signal, sys, threading, time, warnings
warnings.simplefilter("ignore")
host, port, parent = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ppid = os.getppid()

def watch():  # die with the parent, even one killed with SIGKILL
    while True:
        try:
            os.kill(parent, 0)
        except OSError:
            os._exit(0)
        if os.getppid() != ppid:
            os._exit(0)
        time.sleep(0.2)

threading.Thread(target=watch, daemon=True).start()
signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops us (SIGTERM)
from meshcat.servers import zmqserver as z

class Bridge(z.ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda p, **kw: listen(p, address=host, **kw)  # bind host only
        return app

b = Bridge(host=host, port=port or None)
print("zmq_url=" + b.zmq_url)
print("web_url=" + b.web_url, flush=True)
null = os.open(os.devnull, os.O_WRONLY)
os.dup2(null, 1)
os.dup2(null, 2)
try:
    b.run()
except KeyboardInterrupt:
    pass
"""


class _Window(ViewerWindow):
    """meshcat's ViewerWindow on a server we started (no prints, no URL round trip)."""

    def __init__(self, zmq_url: str, web_url: str) -> None:  # noqa: D107
        self.server_proc = None
        self.zmq_url, self.web_url = zmq_url, web_url
        self.connect_zmq()
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, 20000)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


class MeshcatServer:
    """meshcat's ZMQ/websocket server in a subprocess of ours, on ``host:port``.

    ``close()`` (or leaving the ``with`` block) closes our socket, terminates the
    subprocess and waits for it: what meshcat 0.3.2's own ``close()`` should do.
    """

    def __init__(self, host: str = "127.0.0.1", port: int | None = None,
                 timeout: float = 20.0) -> None:
        if port is not None and not 0 < port < 65536:
            raise InputError("<argument>", "--port", f"{port} is not a TCP port")
        env = dict(os.environ, PYTHONWARNINGS="ignore")
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER, host, str(port or 0), str(os.getpid())],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
            env=env, start_new_session=True)
        try:
            lines = self._read_urls(timeout)
        except BaseException:
            self._stop()
            raise
        self.zmq_url = lines["zmq_url"]
        self.web_url = lines["web_url"]
        self.window = _Window(self.zmq_url, self.web_url)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            self.vis = meshcat.Visualizer(window=self.window)

    def _read_urls(self, timeout: float) -> dict[str, str]:
        out: dict[str, str] = {}
        end = time.monotonic() + timeout
        buf = b""
        while "web_url" not in out:
            left = end - time.monotonic()
            ready, _, _ = select.select([self.proc.stdout], [], [], max(0.0, left))
            chunk = os.read(self.proc.stdout.fileno(), 4096) if ready else b""
            if not chunk:
                err = self.proc.stderr.read().decode("utf-8", "replace") \
                    if self.proc.poll() is not None else "no answer"
                last = [ln for ln in err.strip().splitlines() if ln.strip()][-1:] or ["?"]
                raise InputError("<meshcat>", "--host/--port",
                                 f"the meshcat server did not start: {last[0]}")
            buf += chunk
            for line in buf.decode("utf-8", "replace").splitlines():
                if "=" in line:
                    k, v = line.split("=", 1)
                    out[k.strip()] = v.strip()
        return out

    def _stop(self) -> None:
        p = self.proc
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for fh in (p.stdout, p.stderr):
            if fh is not None:
                fh.close()

    def close(self) -> None:
        """Close the socket, stop the server process, reap it."""
        window = getattr(self, "window", None)
        if window is not None:
            window.close()
        self._stop()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
