"""A scene served to the browser: meshcat's server in a process of its own, the scene
sent to it (:mod:`loopdyn.viz.meshcat_view`), until Ctrl-C."""


from __future__ import annotations

import contextlib
import io
import os
import select
import subprocess
import sys
import time
from dataclasses import dataclass


from ..defaults import DEFAULT_PORT  # noqa: F401  (re-exported)
from ..errors import PreviewError
from .scene import Scene


# --- serving --------------------------------------------------------------------------------
from .meshcat_view import HOST, _zmqserver, send_scene
_SERVER = """
import sys
from meshcat.servers.zmqserver import ZMQWebSocketBridge
try:
    port = None if sys.argv[2] == "auto" else int(sys.argv[2])  # auto: the first free one
    bridge = ZMQWebSocketBridge(host=sys.argv[1], port=port)
except OSError as err:
    print("error=" + str(err), flush=True)
    sys.exit(3)
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
bridge.run()
"""


@dataclass
class Served:
    """A running meshcat server showing a scene: ``url`` to open, ``close()`` to stop."""

    url: str
    vis: object
    process: subprocess.Popen

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.vis.window.zmq_socket.close(linger=0)
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def _read_lines(proc: subprocess.Popen, count: int, deadline: float) -> list[str]:
    """Up to ``count`` lines of ``proc``'s stdout, waiting until ``deadline`` at most."""
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    buf = b""
    while buf.count(b"\n") < count and time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            chunk = os.read(fd, 4096)
            if not chunk:  # the server exited
                break
            buf += chunk
    return [line.decode("utf-8", "replace").strip() for line in buf.split(b"\n")[:count]]


def start_server(port: int | None = DEFAULT_PORT, *, host: str = HOST,
                 timeout: float = 20.0) -> tuple[subprocess.Popen, str, str]:
    """Start meshcat's server (zmq + tornado) with its web page on ``host:port``; with
    ``port=None`` on the first port from 7000 up that it can listen on (meshcat's own
    search: each port is really listened on, so no other program can take it between).

    Returns:
        (process, zmq_url, web_url).
    Raises:
        PreviewError: The port is in use or the server did not start.
    """
    if port is not None and not 0 < port < 65536:
        raise PreviewError(f"--port {port}: not a TCP port (1 to 65535)")
    proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVER, host,
                             "auto" if port is None else str(port)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    found = dict(line.partition("=")[::2] for line in _read_lines(
        proc, 2, time.monotonic() + timeout))
    if "zmq_url" in found and "web_url" in found:
        return proc, found["zmq_url"], found["web_url"]
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    if "error" in found:
        raise PreviewError(f"port {port} on {host} is in use ({found['error']}): stop what "
                           "uses it, choose another with --port, or write a page with --html")
    raise PreviewError(f"the meshcat server did not start on {host}:{port}")


def serve(scene: Scene, *, port: int | None = DEFAULT_PORT, loop: bool = True,
          open_browser: bool = False) -> Served:
    """Show ``scene`` on a local meshcat server; the caller prints ``url`` and closes it.

    Raises:
        PreviewError: No browser to open (``open_browser``), or the port is in use.
    """
    import webbrowser

    _zmqserver()  # meshcat.Visualizer imports it
    import meshcat

    browser = None
    if open_browser:
        try:
            browser = webbrowser.get()
        except webbrowser.Error:
            raise PreviewError("no web browser found to open the viewer: open the URL "
                               "yourself (without --open), or write a page with --html"
                               ) from None
    proc, zmq_url, web_url = start_server(port)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            vis = meshcat.Visualizer(zmq_url=zmq_url)
        send_scene(vis, scene, loop=loop)
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    served = Served(web_url, vis, proc)
    if browser is not None:
        browser.open(web_url, new=2)
    return served
