"""A meshcat server on loopback, run as a child process that never outlives its parent.

meshcat's server (``meshcat.servers.zmqserver``) is a tornado web server (page + websocket)
bridged to a ZeroMQ socket that receives commands. This module starts it as
``python -m insectdyn.viz.server`` in a new session (its own process group), with:

- both sockets bound to 127.0.0.1 (meshcat's own server listens on every interface);
- the web port searched upward from the requested one (busy port -> next), or, with
  ``search=False``, exactly the requested port (busy -> :class:`PortInUseError`);
- a watchdog that stops the child when its parent dies, even by SIGKILL.

:meth:`MeshcatServer.stop` signals the whole process group and waits for it, so no server
process is left behind. meshcat 0.3.2's ``Visualizer.close()`` raises, so the client socket
here is a plain ZeroMQ REQ socket.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from insectdyn.errors import InsectdynError, ParameterError

HOST = "127.0.0.1"
DEFAULT_WEB_PORT = 7000  # meshcat's defaults
DEFAULT_ZMQ_PORT = 6000
PORT_ATTEMPTS = 100
START_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 5.0
REPLY_TIMEOUT_MS = 60_000  # a large scene takes a while for the server to store
EXIT_PORT_IN_USE = 3


class PortInUseError(ParameterError):
    """The requested web port is taken (and no search was asked for)."""


class ServerError(InsectdynError, RuntimeError):
    """The meshcat server could not be started or stopped."""


@dataclass
class MeshcatServer:
    """A running meshcat server process and a ZeroMQ client connected to it."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str
    web_port: int
    _socket: Any = field(default=None, repr=False)

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def send_raw(self, cmd_type: str, path: str, data: bytes) -> None:
        """Send one packed meshcat command (as ``ViewerWindow.send`` does) and await 'ok'."""
        import zmq

        if self._socket is None:
            self._socket = zmq.Context.instance().socket(zmq.REQ)
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)
            self._socket.connect(self.zmq_url)
        self._socket.send_multipart([cmd_type.encode(), path.encode(), data])
        try:
            reply = self._socket.recv()
        except zmq.Again as exc:
            raise ServerError(f"meshcat server at {self.zmq_url} did not answer") from exc
        if reply != b"ok":
            raise ServerError(f"meshcat server refused a {cmd_type} command: {reply!r}")

    def send_commands(self, commands: Iterable[Any]) -> None:
        """Replay recorded commands (:class:`insectdyn.viz.meshcat_scene.RecordedCommand`)."""
        for c in commands:
            self.send_raw(c.type, c.path, c.data)

    def stop(self) -> None:
        """Stop the server's process group and wait for it; safe to call twice."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        _terminate_group(self.process)
        with contextlib.suppress(Exception):
            atexit.unregister(self.stop)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _terminate_group(proc: subprocess.Popen) -> None:
    """SIGTERM the child's process group, then SIGKILL if it lingers; reap the child."""
    if proc.returncode is None:
        for sig, wait_s in ((signal.SIGTERM, STOP_TIMEOUT_S), (signal.SIGKILL, STOP_TIMEOUT_S)):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, sig)
            try:
                proc.wait(timeout=wait_s)
                break
            except subprocess.TimeoutExpired:
                continue
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)  # any grandchild left in the group
    if proc.stdout is not None:
        proc.stdout.close()


def start_server(
    port: int | None = None, *, search: bool = True, timeout: float = START_TIMEOUT_S
) -> MeshcatServer:
    """Start a meshcat server on 127.0.0.1 and return once it listens.

    ``port`` is the first web port tried (default 7000); with ``search`` the next free port is
    taken when it is busy, otherwise a busy port raises :class:`PortInUseError`.
    """
    web_port = DEFAULT_WEB_PORT if port is None else _check_port(port)
    args = [
        sys.executable,
        "-u",
        "-m",
        "insectdyn.viz.server",
        "--port",
        str(web_port),
        "--parent-pid",
        str(os.getpid()),
    ]
    if not search:
        args.append("--no-search")
    with tempfile.TemporaryFile() as log:  # the child's stderr, read only on failure
        proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=log,
            start_new_session=True,  # own process group: Ctrl-C reaches us, we stop it
        )
        try:
            urls = _read_urls(proc, timeout)
        except BaseException:
            _terminate_group(proc)
            log.seek(0)
            detail = log.read().decode(errors="replace").strip().splitlines()
            if proc.returncode == EXIT_PORT_IN_USE:
                raise PortInUseError(
                    f"port: {web_port} is in use on {HOST} (pick another --port, or omit it "
                    "to take the next free one)"
                ) from None
            raise ServerError(
                "meshcat server failed to start" + (f": {detail[-1]}" if detail else "")
            ) from None
    server = MeshcatServer(proc, urls["zmq_url"], urls["web_url"], int(urls["web_port"]))
    atexit.register(server.stop)
    return server


def _check_port(port: int) -> int:
    if not isinstance(port, int) or not 1024 <= port <= 65535:
        raise ParameterError(f"port: {port!r} is not a port number in [1024, 65535]")
    return port


def _read_urls(proc: subprocess.Popen, timeout: float) -> dict[str, str]:
    """Read ``key=value`` lines from the child until ``ready``."""
    deadline = time.monotonic() + timeout
    values: dict[str, str] = {}
    while "ready" not in values:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise ServerError("meshcat server did not start in time")
        ready, _, _ = select.select([proc.stdout], [], [], remaining)
        if not ready:
            continue
        line = proc.stdout.readline().decode().strip()
        if not line:
            proc.wait(timeout=STOP_TIMEOUT_S)
            raise ServerError(f"meshcat server exited with code {proc.returncode}")
        key, _, value = line.partition("=")
        values[key] = value
    return values


# ----------------------------------------------------------------------------- child process


def _make_bridge(web_port: int, search: bool):
    """meshcat's ZMQ/websocket bridge with both sockets on loopback."""
    import meshcat.servers.zmqserver as zs

    class LoopbackBridge(zs.ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_on_host(port, **kwargs):
                return listen(port, address=self.host, **kwargs)

            app.listen = listen_on_host
            return app

    # meshcat searches upward from these module defaults (read when the bridge starts).
    zs.DEFAULT_ZMQ_PORT = DEFAULT_ZMQ_PORT
    zs.DEFAULT_FILESERVER_PORT = web_port
    return LoopbackBridge(host=HOST, port=None if search else web_port)


def _watch_parent(parent_pid: int, stop) -> None:
    import tornado.ioloop

    def check() -> None:
        if os.getppid() != parent_pid:
            stop()

    tornado.ioloop.PeriodicCallback(check, 500).start()


def main(argv: list[str] | None = None) -> int:
    """Entry point of the child process: serve until SIGTERM or the parent's death."""
    parser = argparse.ArgumentParser(prog="python -m insectdyn.viz.server")
    parser.add_argument("--port", type=int, default=DEFAULT_WEB_PORT)
    parser.add_argument("--no-search", action="store_true")
    parser.add_argument("--parent-pid", type=int, default=None)
    args = parser.parse_args(argv)
    import asyncio

    import tornado.ioloop

    asyncio.set_event_loop(asyncio.new_event_loop())
    try:
        bridge = _make_bridge(args.port, search=not args.no_search)
    except OSError as exc:
        print(f"port {args.port}: {exc}", file=sys.stderr)
        return EXIT_PORT_IN_USE
    loop = tornado.ioloop.IOLoop.current()

    def stop() -> None:  # safe from a signal handler: schedules the stop on the loop
        loop.asyncio_loop.call_soon_threadsafe(loop.stop)

    signal.signal(signal.SIGTERM, lambda *_: stop())
    signal.signal(signal.SIGINT, lambda *_: stop())
    if args.parent_pid is not None:
        _watch_parent(args.parent_pid, stop)
    port = bridge.fileserver_port
    print(f"zmq_url={bridge.zmq_url}\nweb_url={bridge.web_url}\nweb_port={port}\nready=1")
    sys.stdout.flush()
    # Nothing reads our stdout from here on: a full pipe must not block the server.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    loop.start()
    return 0


if __name__ == "__main__":
    sys.exit(main())
