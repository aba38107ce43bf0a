"""One read-only page served from a thread of its own, updated by server-sent events.

:class:`PageServer` is what the live view (:mod:`mbd.web.server`) and the fleet page
(:mod:`mbd.fleet.server`) share.  Why aiohttp: one well-kept package (aio-libs) that
is both the HTTP server and its test client, with streaming responses for server-sent
events built in, so a page needs no ASGI server beside it and no SSE add-on.  It runs
on its own asyncio loop in one thread the server owns; other threads only hand work
over (``loop.call_soon_threadsafe``), so a slow page never slows the supervisor.

Every route answers ``GET`` (and ``HEAD``) only.  A request whose ``Host`` header is
not the page's address or ``localhost`` on its port is refused (421), so that a
DNS-rebinding page in the user's browser cannot read what the page shows.  Pages are
served on loopback only (they have no authentication).

Routes every page has: ``/`` (its HTML), ``/static/{name}`` (its scripts and styles,
package data: no CDN, no build step), ``/favicon.ico`` (none) and ``/events``
(``text/event-stream``: a ``snapshot`` message, then what :meth:`PageServer.broadcast`
sends, and a comment every :data:`KEEPALIVE` seconds).  Bounds: at most
:data:`MAX_CLIENTS` pages at once; a page whose queue of messages is full has fallen
behind and is disconnected (its browser reconnects and gets a fresh snapshot).
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import threading
from importlib import resources
from typing import Any, Mapping

from aiohttp import web

from mbd.errors import UsageError

__all__ = ["PageServer", "is_loopback", "KEEPALIVE", "MAX_CLIENTS", "SECURITY_HEADERS"]

#: Seconds between keep-alive comments on an idle event stream.
KEEPALIVE = 15.0
#: The most pages served at once.
MAX_CLIENTS = 16
#: Headers of every answer: nothing loaded from elsewhere, nothing cached, no referrer.
SECURITY_HEADERS = {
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


class PageServer:
    """A page of package ``package``'s ``static/`` folder, served on ``host:port``.

    Subclasses name the page (:attr:`title`, used in messages and the thread's name),
    its HTML file and assets, add routes in :meth:`routes`, start feeding it in
    :meth:`started` (on the page's loop) and give :meth:`snapshot`; :meth:`broadcast`
    sends a message to every open page.  ``queue_limit`` messages wait per page.
    """

    title = "page"
    index = "index.html"
    assets: Mapping[str, str] = {}

    def __init__(self, package: str, host: str = "127.0.0.1", port: int = 0, *, queue_limit: int = 1000) -> None:
        if not is_loopback(host):
            raise UsageError(f"the {self.title} is served on loopback only, not on {host!r}")
        self.host = host
        self.port = port
        self._package = package
        self._queue_limit = queue_limit
        self._clients: set[asyncio.Queue[bytes | None]] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._stopping: asyncio.Event | None = None

    # -- what a page adds ----------------------------------------------------------------
    def routes(self, app: web.Application) -> None:
        """Add the page's own routes."""

    def started(self, loop: asyncio.AbstractEventLoop) -> None:
        """The socket listens (on the page's loop): subscribe to what feeds the page."""

    def stopping(self) -> None:
        """The page stops (on the page's loop)."""

    def snapshot(self) -> Any:
        """What a page that opens the event stream gets first."""
        raise NotImplementedError

    # -- life cycle ----------------------------------------------------------------------
    def __enter__(self) -> PageServer:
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
        self._thread = threading.Thread(target=self._serve, name=f"mbd-{self.title.replace(' ', '-')}", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise UsageError(f"the {self.title} did not start on {self.host}:{self.port} within {timeout:g} s")
        if self._failure is not None:
            failure = self._failure
            self._thread.join(timeout)
            raise UsageError(f"cannot serve the {self.title} on {self.host}:{self.port}: {failure}") from None

    def close(self) -> None:
        """Stop serving, close every page's stream, join the thread."""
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
        except BaseException as exc:  # reported to start(); never kills the host process
            self._failure = exc
            self._ready.set()
        finally:
            loop.close()

    async def _main(self) -> None:
        self._stopping = asyncio.Event()
        app = web.Application(middlewares=[self._only_our_host, _read_only])
        app.router.add_get("/", self._index)
        app.router.add_get("/events", self._events)
        app.router.add_get("/static/{name}", self._asset)
        app.router.add_get("/favicon.ico", self._no_icon)
        self.routes(app)
        runner = web.AppRunner(app, access_log=None, handle_signals=False, shutdown_timeout=1.0)
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        await site.start()
        sockets = getattr(getattr(site, "_server", None), "sockets", None) or []
        if sockets:
            self.port = int(sockets[0].getsockname()[1])
        self.started(asyncio.get_running_loop())
        self._ready.set()
        await self._stopping.wait()
        self.stopping()
        for queue in list(self._clients):
            _offer(queue, None)
        await runner.cleanup()

    # -- serving -------------------------------------------------------------------------
    def allowed_hosts(self) -> frozenset[str]:
        """The ``Host`` headers the page answers: its address, or ``localhost``, on its port."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return frozenset({f"{host}:{self.port}".lower(), f"localhost:{self.port}"})

    @web.middleware
    async def _only_our_host(self, request: web.Request, handler: Any) -> web.StreamResponse:
        """Refuse a request whose ``Host`` is another name (DNS rebinding: a page of another site
        whose name was pointed at this address must not read what this page shows)."""
        if (request.headers.get("Host") or "").lower() not in self.allowed_hosts():
            raise web.HTTPMisdirectedRequest(
                text=f"this {self.title} answers only its own address or localhost on its port\n"
            )
        response: web.StreamResponse = await handler(request)
        return response

    def static(self, name: str) -> bytes:
        return resources.files(self._package).joinpath("static").joinpath(name).read_bytes()

    def json_response(self, data: Any) -> web.Response:
        return web.Response(
            text=json.dumps(data, allow_nan=False), content_type="application/json", headers=SECURITY_HEADERS
        )

    def broadcast(self, kind: str, data: Any) -> None:
        """Send one message to every open page (on the page's loop)."""
        payload = sse(kind, data)
        for queue in list(self._clients):
            if not _offer(queue, payload):
                self._clients.discard(queue)  # too far behind: it reconnects for a snapshot
                _offer(queue, None, force=True)

    async def _index(self, request: web.Request) -> web.Response:
        return web.Response(body=self.static(self.index), content_type="text/html", headers=SECURITY_HEADERS)

    async def _asset(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in self.assets:
            raise web.HTTPNotFound()
        return web.Response(body=self.static(name), content_type=self.assets[name], headers=SECURITY_HEADERS)

    async def _no_icon(self, request: web.Request) -> web.Response:
        return web.Response(status=204, headers=SECURITY_HEADERS)

    async def _events(self, request: web.Request) -> web.StreamResponse:
        if len(self._clients) >= MAX_CLIENTS:
            raise web.HTTPServiceUnavailable(text="too many pages open")
        response = web.StreamResponse(
            headers={**SECURITY_HEADERS, "Content-Type": "text/event-stream", "X-Accel-Buffering": "no"}
        )
        await response.prepare(request)
        queue: asyncio.Queue[bytes | None] = asyncio.Queue(maxsize=self._queue_limit)
        self._clients.add(queue)
        try:
            await response.write(b"retry: 1000\n" + sse("snapshot", self.snapshot()))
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


def sse(kind: str, data: Any) -> bytes:
    """One server-sent event of type ``kind`` carrying ``data`` as JSON."""
    return f"event: {kind}\ndata: {json.dumps(data, allow_nan=False, separators=(',', ':'))}\n\n".encode()


def _offer(queue: asyncio.Queue[bytes | None], payload: bytes | None, force: bool = False) -> bool:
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


@web.middleware
async def _read_only(request: web.Request, handler: Any) -> web.StreamResponse:
    if request.method not in ("GET", "HEAD"):
        raise web.HTTPMethodNotAllowed(request.method, ["GET", "HEAD"])
    response: web.StreamResponse = await handler(request)
    return response
