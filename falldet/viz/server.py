"""A meshcat server on 127.0.0.1 in a process of its own, started and ended by us.

meshcat's own launcher scans 1000 ports on every interface's behalf and
``Visualizer.close()`` does not end its process (meshcat 0.3.2), so this module runs
meshcat's ZMQ-websocket bridge itself (``python -m falldet.viz.server``) on ports
chosen here, waits a bounded time for it to listen, and ends its process group on
exit. A web port that is taken, or no free port at all, is a
:class:`~falldet.errors.ConfigError` naming ``viz.port``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import selectors
import signal
import socket
import subprocess
import sys
import time

from falldet.errors import ConfigError

HOST = "127.0.0.1"
#: Exit status of the server process when its port is taken.
PORT_IN_USE = 3


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on now (the OS picks it)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.bind((HOST, 0))
            return int(s.getsockname()[1])
    except OSError as exc:
        raise ConfigError(f"viz.port=0: no free port on {HOST} for the meshcat server ({exc})") from None


def check_port(port: int) -> None:
    """ConfigError if ``port`` on 127.0.0.1 is taken."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((HOST, port))
        except OSError as exc:
            raise ConfigError(f"viz.port={port}: no free port, {HOST}:{port} is in use ({exc.strerror}); "
                              "choose another port or viz.port=0 for any free one") from None


class MeshcatServer:
    """Context manager: a meshcat server process and a :class:`meshcat.Visualizer` connected to it."""

    def __init__(self, port: int = 0, start_timeout_s: float = 30.0) -> None:
        self.port = int(port)
        self.start_timeout_s = float(start_timeout_s)
        self.process: subprocess.Popen | None = None
        self.web_url = ""
        self.visualizer = None

    def __enter__(self) -> MeshcatServer:
        if self.port:
            check_port(self.port)
        web_port = self.port or free_port()
        zmq_port = free_port()
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "falldet.viz.server",
             "--web-port", str(web_port), "--zmq-port", str(zmq_port)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, start_new_session=True,
        )
        try:
            self.web_url = self._wait_for_url()
            self.visualizer = self._connect(f"tcp://{HOST}:{zmq_port}")
        except BaseException:
            self.stop()
            raise
        return self

    def _wait_for_url(self) -> str:
        """The web URL the server prints once it listens; bounded by ``start_timeout_s``."""
        assert self.process is not None and self.process.stdout is not None
        deadline = time.monotonic() + self.start_timeout_s
        selector = selectors.DefaultSelector()
        selector.register(self.process.stdout, selectors.EVENT_READ)
        output = b""
        while time.monotonic() < deadline:
            if selector.select(timeout=0.2):
                output += os.read(self.process.stdout.fileno(), 4096)  # unbuffered: select sees every byte
                for line in output.decode(errors="replace").splitlines():
                    if line.startswith("web_url="):
                        return line.removeprefix("web_url=").strip()
            if self.process.poll() is not None:
                err = self.process.stderr.read().decode().strip().splitlines() if self.process.stderr else []
                if self.process.returncode == PORT_IN_USE:
                    raise ConfigError(f"viz.port={self.port}: no free port for the meshcat server "
                                      f"({err[-1] if err else 'port in use'})")
                raise RuntimeError(f"the meshcat server exited with status {self.process.returncode}: "
                                   + " | ".join(err[-5:]))
        raise RuntimeError(f"the meshcat server did not listen within viz.start_timeout_s={self.start_timeout_s} s")

    def _connect(self, zmq_url: str):
        import meshcat
        import zmq

        with contextlib.redirect_stdout(io.StringIO()):  # ViewerWindow prints the URL; we print it ourselves
            window = meshcat.visualizer.ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
        window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(self.start_timeout_s * 1000))  # a dead server: an error
        window.zmq_socket.setsockopt(zmq.LINGER, 0)
        return meshcat.Visualizer(window=window)

    def stop(self) -> None:
        """End the server's process group (meshcat's ``close()`` does not) and wait for it, bounded."""
        if self.visualizer is not None:
            self.visualizer.window.zmq_socket.close(linger=0)
            self.visualizer = None
        if self.process is not None and self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=5)
        if self.process is not None:
            for stream in (self.process.stdout, self.process.stderr):
                if stream is not None:
                    stream.close()

    def __exit__(self, *exc) -> None:
        self.stop()


def main() -> None:
    """The server process: meshcat's bridge bound to 127.0.0.1 on the given ports; prints its URLs."""
    parser = argparse.ArgumentParser(description="meshcat server on 127.0.0.1")
    parser.add_argument("--web-port", type=int, required=True)
    parser.add_argument("--zmq-port", type=int, required=True)
    args = parser.parse_args()
    import zmq
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    try:
        bridge = ZMQWebSocketBridge(zmq_url=f"tcp://{HOST}:{args.zmq_port}", host=HOST, port=args.web_port)
    except (OSError, zmq.error.ZMQError) as exc:
        print(f"{HOST}:{args.web_port} or :{args.zmq_port}: {exc}", file=sys.stderr)
        sys.exit(PORT_IN_USE)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    bridge.run()


if __name__ == "__main__":
    main()
