"""The hub's log filter: refusals kept, the trace of authorized messages skipped in batches."""

from __future__ import annotations

import os
import re
import select
import time

from mbd.robot.launcher.router import REFUSAL_MARKERS, LogSink, refusal

ANSI_TARGET = "\x1b[2mzenoh::net::routing::interceptor::access_control\x1b[0m\x1b[2m:\x1b[0m"
AUTHORIZED = (
    f"\x1b[2m2026-12-22T06:55:01.961168Z\x1b[0m \x1b[35mTRACE\x1b[0m  rx-1 ThreadId(10) {ANSI_TARGET} "
    "Using cached result: 518c05b424818c37909327cb861eba15 is authorized to Put (egress) on robot/can/rx"
)
REFUSALS = [
    f"\x1b[35mTRACE\x1b[0m rx-0 {ANSI_TARGET} 90f21027c32bd33b on Interface(lo)+Username(observer)+Transport(Tcp) "
    "is unauthorized to Query (ingress) on robot/launcher/stop",
    "WARN acc-0 zenoh_transport::unicast::establishment::accept: UsrPwd extension: Expected extension",
    "WARN acc-0 zenoh_transport::unicast::establishment::accept: UsrPwd extension: Invalid user or password",
    "WARN acc-0 zenoh_link_tls::unicast: acceptor failed: invalid peer certificate: UnknownIssuer",
]


def test_every_line_the_filter_keeps_carries_a_marker_and_an_authorized_line_none() -> None:
    for line in REFUSALS:
        assert refusal(line) is not None, line
        assert any(marker in line.encode() for marker in REFUSAL_MARKERS), line
    assert refusal(AUTHORIZED) is None
    assert not any(marker in AUTHORIZED.encode() for marker in REFUSAL_MARKERS)


def test_the_sink_keeps_the_refusals_of_a_flood_of_authorized_lines_in_order() -> None:
    read, write = os.pipe()
    saved_out, saved_err = os.dup(1), os.dup(2)
    try:
        sink = LogSink(write)  # descriptor 1 is now the sink's pipe; what it keeps goes to ``write``
        os.close(write)
        lines = [AUTHORIZED] * 1500 + [REFUSALS[0]] + [AUTHORIZED] * 1500 + [REFUSALS[3]]
        for line in lines:
            os.write(1, (line + "\n").encode())
        kept = b""
        deadline = time.monotonic() + 10
        while kept.count(b"\n") < 2 and time.monotonic() < deadline:
            if select.select([read], [], [], 0.2)[0]:
                kept += os.read(read, 65536)
        assert kept.decode().splitlines() == [refusal_text(REFUSALS[0]), refusal_text(REFUSALS[3])]
        assert sink.dropped == 0
    finally:
        os.dup2(saved_out, 1)  # the sink's pipe closes: its thread ends
        os.dup2(saved_err, 2)
        os.close(saved_out)
        os.close(saved_err)
        os.close(read)


def refusal_text(line: str) -> str:
    return re.sub(r"\x1b\[[0-9;]*m", "", line)
