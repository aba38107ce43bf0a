"""The HTTP observer: a URL answers with the expected status (and body) within a timeout.

Beyond the seed (Section 6.3 observed CORBA events and processes): a program that
speaks HTTP is observed as a load balancer's health check observes it (nginx's
``health_check``, HAProxy's ``option httpchk``).  Every ``period-ms`` one ``GET``
(``http.client``, on the observer's worker thread, :mod:`mbd.observers.probe`), bounded
by ``timeout-ms`` for the connection and for each read; true when the status is the
expected one and, with ``body``, the first :data:`MAX_BODY_BYTES` of the answer hold
that text.  A refused connection, a timeout, another status or a missing text is
false.  Yields ``correct(<connection>)``.
"""

from __future__ import annotations

import http.client
import ssl
import time
import urllib.parse
from typing import ClassVar

from mbd.models.model import Declaration, Model
from mbd.observers.probe import Outcome, ProbeObserver

__all__ = ["HttpObserver", "MAX_BODY_BYTES"]

#: The most of an answer's body read for the ``body`` check (bytes).
MAX_BODY_BYTES = 64 * 1024


class HttpObserver(ProbeObserver):
    """``<observer kind="http" connection="api" url="http://127.0.0.1:8080/health" period-ms="500"
    timeout-ms="300" status="200" [body="ok"]/>``."""

    kind: ClassVar[str] = "http"
    attributes: ClassVar[frozenset[str]] = ProbeObserver.attributes | {"url", "status", "body", "method"}

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.url = self.text("url")
        parts = urllib.parse.urlsplit(self.url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise self.error(f"url={self.url!r} is not an http:// or https:// URL with a host")
        try:
            self.port = parts.port or (443 if parts.scheme == "https" else 80)
        except ValueError:
            raise self.error(f"url={self.url!r} has a port that is not a number from 1 to 65535") from None
        self.host = parts.hostname
        self.https = parts.scheme == "https"
        self.path = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
        self.status = self.integer("status", 200, minimum=100)
        if self.status > 599:
            raise self.error(f"status={self.status} is not an HTTP status (100 to 599)")
        body = self.optional("body")
        self.body = body.encode("utf-8") if body is not None else None
        self.method = self.choice("method", ("GET", "HEAD"))

    def probe(self) -> Outcome:
        connection: http.client.HTTPConnection
        if self.https:
            connection = http.client.HTTPSConnection(
                self.host, self.port, timeout=self.timeout, context=ssl.create_default_context()
            )
        else:
            connection = http.client.HTTPConnection(self.host, self.port, timeout=self.timeout)
        deadline = time.monotonic() + self.timeout
        try:
            connection.request(self.method, self.path, headers={"User-Agent": "mbd-observer", "Connection": "close"})
            if connection.sock is not None:
                connection.sock.settimeout(max(0.001, deadline - time.monotonic()))
            response = connection.getresponse()
            if response.status != self.status:
                return False, f"{self.url}: status {response.status}, not {self.status}"
            if self.body is not None:
                text = b""
                while len(text) < MAX_BODY_BYTES and time.monotonic() < deadline:
                    chunk = response.read1(MAX_BODY_BYTES - len(text))
                    if not chunk:
                        break
                    text += chunk
                    if self.body in text:
                        return True, ""
                return False, f"{self.url}: the answer does not hold {self.body.decode('utf-8')!r}"
            return True, ""
        except TimeoutError:
            return False, f"{self.url}: no answer within {self.timeout * 1000:g} ms"
        except ConnectionRefusedError:
            return False, f"{self.url}: connection refused"
        except (OSError, http.client.HTTPException) as problem:
            return False, f"{self.url}: {type(problem).__name__}: {problem}"
        finally:
            connection.close()
