"""The simulated CAN bus's socketcand server: a bounded input buffer, and only its own user's connections."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from typing import Iterator

import pytest

from mbd.robot.sim.controllers import Frame
from mbd.robot.sim.socketcand import MAX_MESSAGE, SocketcandServer, peer_uid

pytestmark = pytest.mark.live


@pytest.fixture
def server() -> Iterator[SocketcandServer]:
    frames: list[Frame] = []
    running = SocketcandServer(0, "vcan0", frames.append)
    running.start()
    try:
        yield running
    finally:
        running.close()


def test_megabytes_without_a_message_end_drop_the_connection(server: SocketcandServer) -> None:
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as conn:
        assert conn.recv(64) == b"< hi >"
        sent = 0
        try:
            while sent < 8 * 1024 * 1024:
                conn.sendall(b"x" * 65536)
                sent += 65536
        except OSError:  # reset by the server: what a flood gets
            pass
        conn.settimeout(10)
        try:
            rest = conn.recv(64)
        except ConnectionResetError:
            rest = b""
        assert rest == b""
    print(
        f"\nsocketcand: dropped after {sent} bytes sent without '>' (bound {MAX_MESSAGE} bytes; "
        f"load {os.getloadavg()[0]:.2f})"
    )
    assert server.refused == 1


def test_a_well_formed_client_is_still_served(server: SocketcandServer) -> None:
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as conn:
        assert conn.recv(64) == b"< hi >"
        conn.sendall(b"< open vcan0 >")
        assert conn.recv(64) == b"< ok >"
        assert peer_uid(conn) == os.getuid()  # from this side the peer is the server, of the same user


def test_a_connection_from_another_user_is_closed_before_the_greeting(server: SocketcandServer) -> None:
    code = (
        "import os, socket, sys\n"
        "os.setgid(65534); os.setuid(65534)\n"  # after the imports: the interpreter's files may be root's only
        "c = socket.socket()\n"  # the socket is nobody's: the kernel records who made it
        "c.settimeout(10)\n"
        f"c.connect(('127.0.0.1', {server.port}))\n"
        "print(repr(c.recv(64)))\n"
    )
    assert os.getuid() == 0, "the test switches to the user nobody (65534): run it as root"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "b''", done.stdout + done.stderr  # closed, never greeted
    deadline = time.monotonic() + 5
    while server.refused < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert server.refused == 1
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as conn:  # its own user: served
        assert conn.recv(64) == b"< hi >"
