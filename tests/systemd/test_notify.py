"""sd_notify(3) from :class:`mbd.systemd.notify.Notifier`, against a bound datagram socket."""

from __future__ import annotations

import os
import socket
import uuid
from pathlib import Path

from mbd.systemd.notify import Notifier
from mbd.testing import MockClock

from .listener import NotifySocket


def test_ready_status_watchdog_and_stopping_arrive_as_datagrams(tmp_path: Path) -> None:
    listener = NotifySocket(tmp_path)
    clock = MockClock()
    notifier = Notifier(listener.path, 2_000_000, clock=clock)
    try:
        assert notifier.enabled and notifier.watchdog_interval == 2.0
        assert notifier.status("starting")
        assert not notifier.status("starting")  # unchanged: not sent again
        assert notifier.ready("monitoring")
        assert not notifier.ready("monitoring")  # READY=1 once
        assert notifier.keepalive()
        clock.advance(0.9)
        assert not notifier.keepalive()  # before half the interval
        clock.advance(0.2)
        assert notifier.keepalive()
        assert notifier.stopping("stopping: stop requested")
        assert listener.values("STATUS") == ["starting", "monitoring", "stopping: stop requested"]
        assert listener.values("READY") == ["1"]
        assert listener.values("WATCHDOG") == ["1", "1"]
        assert listener.values("STOPPING") == ["1"]
    finally:
        notifier.close()
        listener.close()


def test_an_abstract_socket_name_is_reached() -> None:
    name = f"mbd-test-{uuid.uuid4().hex}"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    server.bind(b"\0" + name.encode())
    server.settimeout(5)
    notifier = Notifier("@" + name)
    try:
        assert notifier.ready()
        assert server.recv(100) == b"READY=1"
    finally:
        notifier.close()
        server.close()


def test_outside_systemd_every_message_is_a_silent_no_op() -> None:
    notifier = Notifier.from_environment({})
    assert not notifier.enabled and notifier.watchdog_interval is None
    assert not notifier.ready() and not notifier.keepalive() and not notifier.stopping()


def test_the_environment_is_read_once_and_removed_so_children_never_speak_for_the_service(tmp_path: Path) -> None:
    env = {
        "NOTIFY_SOCKET": str(tmp_path / "n.sock"),
        "WATCHDOG_USEC": "4000000",
        "WATCHDOG_PID": str(os.getpid()),
        "OTHER": "kept",
    }
    notifier = Notifier.from_environment(env)
    assert notifier.enabled and notifier.watchdog_interval == 4.0
    assert env == {"OTHER": "kept"}


def test_a_watchdog_meant_for_another_process_is_not_pinged(tmp_path: Path) -> None:
    env = {"NOTIFY_SOCKET": str(tmp_path / "n.sock"), "WATCHDOG_USEC": "4000000", "WATCHDOG_PID": "1"}
    assert Notifier.from_environment(env).watchdog_interval is None
    assert Notifier.from_environment({"NOTIFY_SOCKET": "/x", "WATCHDOG_USEC": "soon"}).watchdog_interval is None


def test_a_vanished_socket_costs_one_dropped_message_not_an_error(tmp_path: Path) -> None:
    listener = NotifySocket(tmp_path)
    notifier = Notifier(listener.path)
    listener.close()
    os.unlink(listener.path)
    assert not notifier.ready()
    assert notifier.dropped == 1
    notifier.close()
