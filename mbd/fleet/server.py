"""The fleet page: every robot's health, phase, last diagnosis, repairs and findings, live.

In the style of the live view (:mod:`mbd.web.server`: aiohttp on its own loop in
one thread, read-only routes, server-sent events, no CDN), fed by a
:class:`~mbd.fleet.watch.FleetWatch`:

- ``/``: the page (``static/fleet.html``), its script and styles under ``/static/``;
- ``/api/fleet``: every robot's record once, as JSON (``{"robots": [...]}``);
- ``/events``: ``text/event-stream``: a ``snapshot`` message, then one ``robot``
  message per change (the robot's record, as ``mbd fleet --format json`` prints it).

Each robot whose supervisor serves a live view (``mbd supervise --http``) links to
it.  Served on loopback only, as the live view is (no authentication).
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from importlib import resources
from typing import Any

from aiohttp import web

from mbd.errors import UsageError
from mbd.fleet.state import RobotView
from mbd.fleet.watch import FleetWatch
from mbd.web.server import is_loopback

__all__ = ["FleetPage", "MAX_CLIENTS", "QUEUE_LIMIT"]

MAX_CLIENTS = 16
#: Messages queued per page before a page that fell behind is disconnected (it reconnects).
QUEUE_LIMIT = 1000
KEEPALIVE = 15.0
_STATIC = {"fleet.js": "text/javascript", "fleet.css": "text/css"}
_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; style-src 'self'; script-src 'self'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def _static(name: str) -> bytes:
    return resources.files("mbd.fleet").joinpath("static").joinpath(name).read_bytes()


def _sse(kind: str, data: Any) -> bytes:
    return f"event: {kind}\ndata: {json.dumps(data, allow_nan=False, separators=(',', ':'))}\n\n".encode()


class FleetPage:
    """The fleet page of one watch; ``start()`` serves it, ``close()`` stops; :attr:`url`."""

    def __init__(self, watch: FleetWatch, host: str = "127.0.0.1", port: int = 0) -> None:
        if not is_loopback(host):
            raise UsageError(f"the fleet page is served on loopback only, not on {host!r}")
        self.watch = watch
        self.host = host
        self.port = port
        self._records: dict[str, dict[str, Any]] = {}
        self._clients: set[asyncio.Queue[bytes | None]] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._stopping: asyncio.Event | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def start(self, timeout: float = 10.0) -> None:
        self._thread = threading.Thread(target=self._serve, name="mbd-fleet-page", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout) or self._failure is not None:
            raise UsageError(f"cannot serve the fleet page on {self.host}:{self.port}: {self._failure or 'timeout'}")

    def close(self) -> None:
        loop = self._loop
        if loop is not None and self._stopping is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self._stopping.set)
        if self._thread is not None:
            self._thread.join(10.0)
            self._thread = None

    def _serve(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._main())
        except BaseException as exc:  # reported to start()
            self._failure = exc
            self._ready.set()
        finally:
            loop.close()

    async def _main(self) -> None:
        self._stopping = asyncio.Event()
        app = web.Application(middlewares=[_read_only])
        app.router.add_get("/", self._index)
        app.router.add_get("/api/fleet", self._api)
        app.router.add_get("/events", self._events)
        app.router.add_get("/static/{name}", self._asset)
        app.router.add_get("/favicon.ico", self._no_icon)
        runner = web.AppRunner(app, access_log=None, handle_signals=False, shutdown_timeout=1.0)
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        await site.start()
        sockets = getattr(getattr(site, "_server", None), "sockets", None) or []
        if sockets:
            self.port = int(sockets[0].getsockname()[1])
        loop = asyncio.get_running_loop()

        def hand_over(view: RobotView, at: float) -> None:  # on the watch's thread: only enqueue
            loop.call_soon_threadsafe(self._dispatch, view.to_json(at))

        self.watch.subscribe(hand_over)
        now = time.time()
        for view in self.watch.robots():
            self._records.setdefault(view.robot, view.to_json(now))
        self._ready.set()
        await self._stopping.wait()
        for client in list(self._clients):
            _offer(client, None)
        await runner.cleanup()

    def _dispatch(self, record: dict[str, Any]) -> None:
        self._records[record["robot"]] = record
        payload = _sse("robot", record)
        for client in list(self._clients):
            if not _offer(client, payload):
                self._clients.discard(client)
                _offer(client, None, force=True)

    def _snapshot(self) -> dict[str, Any]:
        return {"robots": [self._records[name] for name in sorted(self._records)], "at": time.time()}

    async def _index(self, request: web.Request) -> web.Response:
        return web.Response(body=_static("fleet.html"), content_type="text/html", headers=_HEADERS)

    async def _asset(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in _STATIC:
            raise web.HTTPNotFound()
        return web.Response(body=_static(name), content_type=_STATIC[name], headers=_HEADERS)

    async def _no_icon(self, request: web.Request) -> web.Response:
        return web.Response(status=204, headers=_HEADERS)

    async def _api(self, request: web.Request) -> web.Response:
        return web.Response(text=json.dumps(self._snapshot(), allow_nan=False), content_type="application/json",
                            headers=_HEADERS)

    async def _events(self, request: web.Request) -> web.StreamResponse:
        if len(self._clients) >= MAX_CLIENTS:
            raise web.HTTPServiceUnavailable(text="too many pages open")
        response = web.StreamResponse(headers={**_HEADERS, "Content-Type": "text/event-stream", "X-Accel-Buffering": "no"})
        await response.prepare(request)
        client: asyncio.Queue[bytes | None] = asyncio.Queue(maxsize=QUEUE_LIMIT)
        self._clients.add(client)
        try:
            await response.write(b"retry: 1000\n" + _sse("snapshot", self._snapshot()))
            while True:
                try:
                    payload = await asyncio.wait_for(client.get(), KEEPALIVE)
                except asyncio.TimeoutError:
                    payload = b": keep-alive\n\n"
                if payload is None:
                    break
                await response.write(payload)
        except (ConnectionResetError, asyncio.CancelledError):
            pass
        finally:
            self._clients.discard(client)
        return response


def _offer(client: "asyncio.Queue[bytes | None]", payload: bytes | None, force: bool = False) -> bool:
    try:
        client.put_nowait(payload)
        return True
    except asyncio.QueueFull:
        if force:
            try:
                client.get_nowait()
                client.put_nowait(payload)
            except (asyncio.QueueEmpty, asyncio.QueueFull):
                pass
        return False


@web.middleware
async def _read_only(request: web.Request, handler: Any) -> web.StreamResponse:
    if request.method not in ("GET", "HEAD"):
        raise web.HTTPMethodNotAllowed(request.method, ["GET", "HEAD"])
    response: web.StreamResponse = await handler(request)
    return response
