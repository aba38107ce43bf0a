"""The web stack's backend: a small HTTP service (standard library only) that keeps its data in Redis.

    python backend.py --port PORT --redis-port PORT

* ``GET /api/visits`` counts a visit in Redis (``INCR``) and answers ``{"visits": N}``;
* ``GET /health`` answers ``200 ok`` when Redis answers and still holds the data the
  backend wrote when it started (``web_stack:catalog``), else ``503``.

Redis runs without persistence, so a restarted Redis is empty: the backend writes its
catalog again only when it starts.  That is why the model says the backend depends
strongly on Redis: after Redis restarts, the backend must restart too.  Redis is
spoken to through a plain socket (the RESP protocol, :class:`Resp`), one connection
per request, so a Redis that comes back is reached again without any reconnect logic.
"""

from __future__ import annotations

import argparse
import http.server
import json
import socket
import sys
import time
from typing import Any

CATALOG_KEY = "web_stack:catalog"
VISITS_KEY = "web_stack:visits"


class RespError(Exception):
    """Redis answered with an error, or the connection broke."""


class Resp:
    """A minimal RESP (REdis Serialization Protocol) client on one TCP connection."""

    def __init__(self, port: int, host: str = "127.0.0.1", timeout: float = 0.5) -> None:
        self.link = socket.create_connection((host, port), timeout=timeout)
        self.reader = self.link.makefile("rb")

    def call(self, *words: str) -> Any:
        command = b"*%d\r\n" % len(words) + b"".join(b"$%d\r\n%s\r\n" % (len(w.encode()), w.encode()) for w in words)
        self.link.sendall(command)
        return self._reply()

    def _line(self) -> bytes:
        line = self.reader.readline(65536)
        if not line.endswith(b"\r\n"):
            raise RespError("the connection closed")
        return line[:-2]

    def _reply(self) -> Any:
        line = self._line()
        kind, rest = line[:1], line[1:]
        if kind == b"+":
            return rest.decode()
        if kind == b"-":
            raise RespError(rest.decode())
        if kind == b":":
            return int(rest)
        if kind == b"$":
            size = int(rest)
            if size < 0:
                return None
            data = self.reader.read(size + 2)
            return data[:-2].decode()
        if kind == b"*":
            return [self._reply() for _ in range(int(rest))]
        raise RespError(f"unexpected reply {line[:40]!r}")

    def close(self) -> None:
        self.reader.close()
        self.link.close()


def redis_call(port: int, *words: str) -> Any:
    client = Resp(port)
    try:
        return client.call(*words)
    finally:
        client.close()


def write_catalog(port: int, wait: float = 15.0) -> None:
    """Write the backend's start-up data; Redis may still be starting, so retry for ``wait`` seconds."""
    deadline = time.monotonic() + wait
    while True:
        try:
            redis_call(port, "SET", CATALOG_KEY, json.dumps({"items": ["tea", "coffee"]}))
            return
        except (OSError, RespError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def make_handler(redis_port: int) -> type[http.server.BaseHTTPRequestHandler]:
    class Handler(http.server.BaseHTTPRequestHandler):
        def _answer(self, status: int, body: str, kind: str = "text/plain") -> None:
            data = body.encode()
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self) -> None:  # noqa: N802 - the standard library's name
            try:
                if self.path == "/health":
                    held = redis_call(redis_port, "EXISTS", CATALOG_KEY)
                    self._answer(200, "ok\n") if held == 1 else self._answer(503, "the store lost the catalog\n")
                elif self.path == "/api/visits":
                    visits = redis_call(redis_port, "INCR", VISITS_KEY)
                    self._answer(200, json.dumps({"visits": visits}) + "\n", "application/json")
                else:
                    self._answer(404, "not found\n")
            except (OSError, RespError) as problem:
                self._answer(503, f"the store does not answer: {problem}\n")

        def log_message(self, *args: Any) -> None:
            pass

    return Handler


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="the web stack's backend")
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--redis-port", type=int, required=True)
    args = parser.parse_args(argv)
    write_catalog(args.redis_port)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", args.port), make_handler(args.redis_port))
    server.daemon_threads = True
    print(f"backend on 127.0.0.1:{args.port}, store on 127.0.0.1:{args.redis_port}", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
