"""The TCP observer: a TCP connect to an address succeeds within a timeout.

Beyond the seed (Section 6.3): the simplest health check of a program that
listens, as a load balancer's ``check port`` does.  Every ``period-ms`` one
``socket.create_connection`` on the observer's worker thread
(:mod:`mbd.observers.probe`), bounded by ``timeout-ms``; true when it connects.  A
process that is stopped (``SIGSTOP``) still has its socket accepted by the kernel,
so ``send`` and ``expect`` make the check an exchange: the bytes of ``send``
(``\\r``, ``\\n`` and ``\\t`` escapes allowed) are written and the answer, read
until the timeout, must hold ``expect`` (``send="PING\\r\\n" expect="+PONG"`` for
Redis).  Yields ``correct(<connection>)``.
"""

from __future__ import annotations

import socket
import time
from typing import ClassVar

from mbd.models.model import Declaration, Model
from mbd.observers.probe import Outcome, ProbeObserver

__all__ = ["TcpObserver", "parse_address", "MAX_ANSWER_BYTES"]

#: The most of an answer read for ``expect`` (bytes).
MAX_ANSWER_BYTES = 64 * 1024
_ESCAPES = {"\\r": "\r", "\\n": "\n", "\\t": "\t", "\\\\": "\\"}


def parse_address(text: str) -> tuple[str, int]:
    """``host:port`` or ``[v6]:port`` -> (host, port); ValueError saying what is wrong."""
    host, colon, port = text.strip().rpartition(":")
    host = host.strip("[]")
    if not colon or not host:
        raise ValueError("is not HOST:PORT")
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError("has a port that is not a number from 1 to 65535")
    return host, int(port)


def _unescape(text: str) -> str:
    out, i = [], 0
    while i < len(text):
        pair = text[i : i + 2]
        if pair in _ESCAPES:
            out.append(_ESCAPES[pair])
            i += 2
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


class TcpObserver(ProbeObserver):
    """``<observer kind="tcp" connection="store" address="127.0.0.1:6379" period-ms="500"
    timeout-ms="300" [send="PING\\r\\n" expect="+PONG"]/>``."""

    kind: ClassVar[str] = "tcp"
    attributes: ClassVar[frozenset[str]] = ProbeObserver.attributes | {"address", "send", "expect"}

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.address = self.text("address")
        try:
            self.host, self.port = parse_address(self.address)
        except ValueError as problem:
            raise self.error(f"address={self.address!r} {problem}") from None
        send, expect = self.optional("send"), self.optional("expect")
        if send is not None and expect is None:
            raise self.error("send=... needs expect=..., the text the answer must hold")
        self.send = _unescape(send).encode("utf-8") if send is not None else None
        self.expect = _unescape(expect).encode("utf-8") if expect is not None else None

    def probe(self) -> Outcome:
        deadline = time.monotonic() + self.timeout
        try:
            with socket.create_connection((self.host, self.port), timeout=self.timeout) as link:
                if self.expect is None:
                    return True, ""
                if self.send:
                    link.sendall(self.send)
                answer = b""
                while len(answer) < MAX_ANSWER_BYTES:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        break
                    link.settimeout(left)
                    chunk = link.recv(4096)
                    if not chunk:
                        break
                    answer += chunk
                    if self.expect in answer:
                        return True, ""
                return False, f"{self.address}: the answer does not hold {self.expect.decode('utf-8')!r}"
        except TimeoutError:
            return False, f"{self.address}: no answer within {self.timeout * 1000:g} ms"
        except ConnectionRefusedError:
            return False, f"{self.address}: connection refused"
        except OSError as problem:
            return False, f"{self.address}: {problem.strerror or problem}"
