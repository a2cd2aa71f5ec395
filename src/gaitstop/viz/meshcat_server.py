"""A meshcat server that listens where it is told: loopback unless asked otherwise.

meshcat's own server (``meshcat.servers.zmqserver``) binds its ZeroMQ socket
to 127.0.0.1 but its web server to every interface (0.0.0.0 and ::), while it
prints a 127.0.0.1 URL: anyone on the network could watch, and send commands
through the page's websocket. This module runs the same bridge with its web
server bound to ``--host`` only; :class:`ViewerServer` starts it as a
subprocess and stops it.

Run as ``python -m gaitstop.viz.meshcat_server --host 127.0.0.1``: it prints
``zmq_url=…`` and ``web_url=…`` lines, as meshcat's server does.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import socket
import subprocess
import sys
import tempfile
import time

from gaitstop.errors import SettingError

LOOPBACK = "127.0.0.1"
"""The default host of the viewer's web server."""
STARTUP_TIMEOUT = 30.0
"""Seconds the server may take to print its URLs."""


def _bridge_class():
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class HostBridge(ZMQWebSocketBridge):
        """meshcat's bridge with its web server listening on ``host`` only."""

        def setup_zmq(self, url):
            # commands come from this machine only, whatever the page's host
            return super().setup_zmq(url.replace(f"//{self.host}:", f"//{LOOPBACK}:"))

        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **options: listen(port, address=self.host, **options)
            return app

    return HostBridge


def check_host(host: str) -> None:
    """Raise :class:`~gaitstop.errors.SettingError` unless a server can listen on ``host``."""
    try:
        family = socket.getaddrinfo(host, None)[0][0]
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.bind((host, 0))
    except (OSError, UnicodeError) as error:
        raise SettingError("host", host, f"not an address of this machine ({error})") from None


class ViewerServer:
    """The meshcat server as a subprocess, its web server bound to ``host``.

    Parameters
    ----------
    host : str
        Address the web server listens on (default loopback; ``0.0.0.0`` to
        let other machines watch).

    Attributes
    ----------
    process : subprocess.Popen
    zmq_url, web_url : str
        Where a ``meshcat.Visualizer(zmq_url=…)`` connects, and the page to open.

    Raises
    ------
    SettingError
        ``host`` is not an address of this machine.
    RuntimeError
        The server exited or printed no URLs within :data:`STARTUP_TIMEOUT` seconds.
    """

    def __init__(self, host: str = LOOPBACK):
        check_host(host)
        command = [sys.executable, "-u", "-m", "gaitstop.viz.meshcat_server", "--host", host]
        # Its output goes to a file, never a pipe nobody reads once it runs.
        self._output = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 - closed by stop()
        self.process = subprocess.Popen(command, stdout=self._output, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + STARTUP_TIMEOUT
        urls: dict[str, str] = {}
        while len(urls) < 2 and self.process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
            self._output.seek(0)
            urls = dict(re.findall(r"^(zmq_url|web_url)=(\S+)$", self._output.read(), re.M))
        if len(urls) < 2:
            self._output.seek(0)
            lines = self._output.read().strip().splitlines()
            self.stop()
            raise RuntimeError(
                f"the meshcat server on {host} did not start: {lines[-1] if lines else 'no output'}"
            )
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]

    def stop(self) -> None:
        """Stop the server (terminate, then kill after 5 s)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._output.close()


def main(argv: list[str] | None = None) -> None:
    """Serve meshcat's page on ``--host`` and listen for ZeroMQ commands on loopback."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--host", default=LOOPBACK)
    arguments = parser.parse_args(argv)
    bridge = _bridge_class()(host=arguments.host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
