"""`gaitstop view` stops its meshcat server on every exit path (issue 13, item 8)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

PROC = Path("/proc")


def _children(pid: int) -> list[int]:
    children = []
    for entry in PROC.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            children.append(int(entry.name))
    return children


def _alive(pid: int) -> bool:
    try:
        state = (PROC / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not PROC.is_dir(), reason="needs /proc to find the server process")
@pytest.mark.parametrize("ending", ["sigterm", "no-wait"])
def test_the_meshcat_server_stops_with_the_viewer(ending):
    command = [sys.executable, "-m", "gaitstop.cli", "view", "--controller", "balancing"]
    command += ["--scenario", "thesis", "--duration", "0.05"]
    if ending == "no-wait":
        command.append("--no-wait")
    viewer = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    servers: list[int] = []
    deadline = time.monotonic() + 120
    for line in viewer.stdout:
        servers = servers or _children(viewer.pid)
        if "streamed" in line or time.monotonic() > deadline:
            break
    assert servers, "the viewer started no server process"
    if ending == "sigterm":
        viewer.send_signal(signal.SIGTERM)
    viewer.communicate(timeout=60)
    for _ in range(50):
        if not any(_alive(pid) for pid in servers):
            break
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in servers)
    for pid in servers:
        if _alive(pid):
            os.kill(pid, signal.SIGKILL)


def _listening(pid: int) -> set[str]:
    import psutil

    return {c.laddr.ip for c in psutil.Process(pid).net_connections("inet") if c.status == "LISTEN"}


def test_the_viewer_server_listens_on_loopback_unless_told_otherwise():
    """meshcat's own server serves its page on every interface; gaitstop's on the host asked."""
    from gaitstop.viz.meshcat_server import ViewerServer

    server = ViewerServer()
    try:
        assert _listening(server.process.pid) == {"127.0.0.1"}
        assert server.web_url.startswith("http://127.0.0.1:")
    finally:
        server.stop()
    assert server.process.poll() is not None
    everywhere = ViewerServer("0.0.0.0")
    try:  # the page for other machines, the command socket still on loopback
        assert _listening(everywhere.process.pid) == {"0.0.0.0", "127.0.0.1"}
        assert everywhere.zmq_url.startswith("tcp://127.0.0.1:")
    finally:
        everywhere.stop()


@pytest.mark.parametrize("host", ["no-such-host.invalid", "192.0.2.1", ""])
def test_a_host_the_server_cannot_listen_on_is_a_setting_error(host):
    from gaitstop.errors import SettingError
    from gaitstop.viz.meshcat_server import ViewerServer

    with pytest.raises(SettingError, match="host"):
        ViewerServer(host)
