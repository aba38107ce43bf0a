"""The live view's HTTP server: one read-only page, updated by server-sent events.

Why aiohttp: one well-kept package (aio-libs) that is both the HTTP server and
its test client, with streaming responses for server-sent events built in, so
the view needs no ASGI server beside it (Starlette would need uvicorn) and no
SSE add-on.  It runs on its own asyncio loop in one thread the
:class:`LiveView` owns; the supervisor's thread only hands each event over
(``loop.call_soon_threadsafe``), so a slow page never slows the supervisor.

Routes, every one ``GET`` (the page only reads; any other method is refused):

- ``/``: the page (``static/index.html``), with its script and styles under
  ``/static/`` (package data: no CDN, no build step);
- ``/graph.svg``: the component graph (:mod:`mbd.web.graph`);
- ``/api/state``: the whole state once, as JSON (:meth:`ViewState.snapshot`);
  ``/api/state?at=T`` the state as it was at Unix time T, rebuilt from the events
  the log holds (the page's ``/?at=T`` shows that moment, not live);
- ``/events``: ``text/event-stream``: first a ``snapshot`` message, then one
  ``update`` message per supervisor event (the event, the components whose
  state it changed), and a comment every :data:`KEEPALIVE` seconds.

Requests whose ``Host`` header is not the view's address or ``localhost`` on its port
are refused (421), so that a DNS-rebinding page in the user's browser cannot read the state.

Bounds: the state holds :data:`~mbd.web.state.EVENT_LIMIT` events; each page's
queue holds as many messages, and a page that falls that far behind is
disconnected (its browser reconnects and gets a fresh snapshot); at most
:data:`MAX_CLIENTS` pages at once.
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import threading
from importlib import resources
from typing import Any, Callable

from aiohttp import web

from mbd.errors import UsageError
from mbd.models.model import Model
from mbd.supervision.events import Event, EventLog
from mbd.web.graph import graph_svg
from mbd.web.state import EVENT_LIMIT, ViewState

__all__ = ["LiveView", "parse_http_address", "is_loopback", "KEEPALIVE", "MAX_CLIENTS", "DEFAULT_PORT"]

#: Seconds between keep-alive comments on an idle event stream.
KEEPALIVE = 15.0
#: The most pages served at once.
MAX_CLIENTS = 16
DEFAULT_PORT = 8080

_STATIC = {
    "app.js": "text/javascript", "timeline.js": "text/javascript",
    "style.css": "text/css", "timeline.css": "text/css",
}
_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback addresses (127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def parse_http_address(text: str) -> tuple[str, int]:
    """``HOST:PORT``, ``:PORT`` or ``PORT`` (host 127.0.0.1); only loopback hosts are served.

    The page has no authentication yet, so serving it beyond this machine is refused.
    """
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host, port_text = "", text
    host = host.strip("[]") or "127.0.0.1"
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise UsageError(f"--http {text!r}: expected HOST:PORT with a port from 0 to 65535")
    if not is_loopback(host):
        raise UsageError(f"--http {text!r}: the live view is served on loopback only (127.0.0.1, ::1, localhost), "
                         "since it has no authentication")
    return host, int(port_text)


def _static(name: str) -> bytes:
    return resources.files("mbd.web").joinpath("static").joinpath(name).read_bytes()


class LiveView:
    """The page of one supervisor, fed by its :class:`EventLog` and its model.

    ``with LiveView(model, log, port=0) as view: view.url`` serves it on a free
    port; :meth:`start` and :meth:`close` do the same by hand.  Events already in
    the log are shown; every later one is pushed to every open page.
    """

    def __init__(self, model: Model, log: EventLog, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 *, event_limit: int = EVENT_LIMIT) -> None:
        if not is_loopback(host):
            raise UsageError(f"the live view is served on loopback only, not on {host!r}")
        self.model = model
        self.log = log
        self.host = host
        self.port = port
        self.state = ViewState(model, event_limit=event_limit)
        self._event_limit = event_limit
        self._svg = graph_svg(model).encode()
        self._clients: set[asyncio.Queue[bytes | None]] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._runner: web.AppRunner | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._unsubscribe: Callable[[], None] | None = None
        self._stopping: asyncio.Event | None = None
        self._backfilled: set[int] = set()

    # -- life cycle ----------------------------------------------------------------------
    def __enter__(self) -> "LiveView":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def start(self, timeout: float = 10.0) -> None:
        """Serve in a thread of our own; returns once the socket listens."""
        self._thread = threading.Thread(target=self._serve, name="mbd-live-view", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise UsageError(f"the live view did not start on {self.host}:{self.port} within {timeout:g} s")
        if self._failure is not None:
            failure = self._failure
            self._thread.join(timeout)
            raise UsageError(f"cannot serve the live view on {self.host}:{self.port}: {failure}") from None

    def close(self) -> None:
        """Stop serving, close every page's stream, join the thread."""
        if self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None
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
        except BaseException as exc:  # reported to start(); never kills the supervisor
            self._failure = exc
            self._ready.set()
        finally:
            loop.close()

    async def _main(self) -> None:
        self._stopping = asyncio.Event()
        app = web.Application(middlewares=[self._only_our_host, _read_only])
        app.router.add_get("/", self._index)
        app.router.add_get("/graph.svg", self._graph)
        app.router.add_get("/api/state", self._api_state)
        app.router.add_get("/events", self._events)
        app.router.add_get("/static/{name}", self._asset)
        app.router.add_get("/favicon.ico", self._no_icon)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False, shutdown_timeout=1.0)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        server = getattr(site, "_server", None)
        sockets = getattr(server, "sockets", None) or []
        if sockets:
            self.port = int(sockets[0].getsockname()[1])
        loop = asyncio.get_running_loop()

        def hand_over(event: Event) -> None:  # on the supervisor's thread: only enqueue
            loop.call_soon_threadsafe(self._dispatch, event)

        # every later event through the loop, then the events already logged (an event
        # logged in between is in both: the hand-over skips what the backfill took)
        self._unsubscribe = self.log.subscribe(hand_over)
        backfill = self.log.events()
        self._backfilled = {id(e) for e in backfill}
        self.state.extend(backfill)
        self._ready.set()
        await self._stopping.wait()
        for queue in list(self._clients):
            _offer(queue, None)
        await self._runner.cleanup()

    def allowed_hosts(self) -> frozenset[str]:
        """The ``Host`` headers the view answers: its address, or ``localhost``, on its port."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return frozenset({f"{host}:{self.port}".lower(), f"localhost:{self.port}"})

    @web.middleware
    async def _only_our_host(self, request: web.Request, handler: Any) -> web.StreamResponse:
        """Refuse a request whose ``Host`` is another name (DNS rebinding: a page of another site
        whose name was pointed at this address must not read the state)."""
        if (request.headers.get("Host") or "").lower() not in self.allowed_hosts():
            raise web.HTTPMisdirectedRequest(text="this view answers only its own address or localhost on its port\n")
        response: web.StreamResponse = await handler(request)
        return response

    # -- events --------------------------------------------------------------------------
    def _dispatch(self, event: Event) -> None:
        if self._backfilled:
            if id(event) in self._backfilled:
                return
            self._backfilled.clear()  # events arrive in order: none later was backfilled
        try:
            message = self.state.apply(event)
        except Exception:  # a view never fails on an event
            return
        payload = _sse("update", message)
        for queue in list(self._clients):
            if not _offer(queue, payload):
                self._clients.discard(queue)  # too far behind: it reconnects for a snapshot
                _offer(queue, None, force=True)

    # -- handlers ------------------------------------------------------------------------
    async def _index(self, request: web.Request) -> web.Response:
        return web.Response(body=_static("index.html"), content_type="text/html", headers=_HEADERS)

    async def _asset(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in _STATIC:
            raise web.HTTPNotFound()
        return web.Response(body=_static(name), content_type=_STATIC[name], headers=_HEADERS)

    async def _no_icon(self, request: web.Request) -> web.Response:
        return web.Response(status=204, headers=_HEADERS)

    async def _graph(self, request: web.Request) -> web.Response:
        return web.Response(body=self._svg, content_type="image/svg+xml", headers=_HEADERS)

    async def _api_state(self, request: web.Request) -> web.Response:
        at = request.query.get("at")
        if at is None:
            snapshot = self.state.snapshot()
        else:
            try:
                moment = float(at)
            except ValueError:
                raise web.HTTPBadRequest(text="at must be Unix seconds") from None
            if moment != moment:
                raise web.HTTPBadRequest(text="at must be Unix seconds")
            snapshot = self.state_at(moment).snapshot()
        return web.Response(text=json.dumps(snapshot, allow_nan=False),
                            content_type="application/json", headers=_HEADERS)

    def state_at(self, moment: float) -> ViewState:
        """The view as it was at ``moment``, rebuilt from the events the log still holds."""
        past = ViewState(self.model, event_limit=self._event_limit)
        past.extend(e for e in self.log.events() if e.at <= moment)
        return past

    async def _events(self, request: web.Request) -> web.StreamResponse:
        if len(self._clients) >= MAX_CLIENTS:
            raise web.HTTPServiceUnavailable(text="too many pages open")
        response = web.StreamResponse(headers={**_HEADERS, "Content-Type": "text/event-stream",
                                               "X-Accel-Buffering": "no"})
        await response.prepare(request)
        queue: asyncio.Queue[bytes | None] = asyncio.Queue(maxsize=self._event_limit)
        self._clients.add(queue)
        try:
            await response.write(b"retry: 1000\n" + _sse("snapshot", self.state.snapshot()))
            while True:
                try:
                    payload = await asyncio.wait_for(queue.get(), KEEPALIVE)
                except asyncio.TimeoutError:
                    payload = b": keep-alive\n\n"
                if payload is None:
                    break
                await response.write(payload)
        except (ConnectionResetError, asyncio.CancelledError):
            pass
        finally:
            self._clients.discard(queue)
        return response


def _offer(queue: "asyncio.Queue[bytes | None]", payload: bytes | None, force: bool = False) -> bool:
    try:
        queue.put_nowait(payload)
        return True
    except asyncio.QueueFull:
        if force:
            try:
                queue.get_nowait()
                queue.put_nowait(payload)
            except (asyncio.QueueEmpty, asyncio.QueueFull):
                pass
        return False


def _sse(kind: str, data: Any) -> bytes:
    return f"event: {kind}\ndata: {json.dumps(data, allow_nan=False, separators=(',', ':'))}\n\n".encode()


@web.middleware
async def _read_only(request: web.Request, handler: Any) -> web.StreamResponse:
    if request.method not in ("GET", "HEAD"):
        raise web.HTTPMethodNotAllowed(request.method, ["GET", "HEAD"])
    response: web.StreamResponse = await handler(request)
    return response
