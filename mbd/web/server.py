"""The live view's HTTP server: one read-only page, updated by server-sent events.

A :class:`~mbd.web.page.PageServer` (aiohttp on its own loop in one thread the
view owns); the supervisor's thread only hands each event over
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
from typing import Callable

from aiohttp import web

from mbd.errors import UsageError
from mbd.events import Event, EventLog
from mbd.models.model import Model
from mbd.web.graph import graph_svg
from mbd.web.page import KEEPALIVE, MAX_CLIENTS, SECURITY_HEADERS, PageServer, is_loopback
from mbd.web.state import EVENT_LIMIT, ViewState

__all__ = ["LiveView", "parse_http_address", "is_loopback", "KEEPALIVE", "MAX_CLIENTS", "DEFAULT_PORT"]

DEFAULT_PORT = 8080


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
        raise UsageError(
            f"--http {text!r}: the live view is served on loopback only (127.0.0.1, ::1, localhost), "
            "since it has no authentication"
        )
    return host, int(port_text)


class LiveView(PageServer):
    """The page of one supervisor, fed by its :class:`EventLog` and its model.

    ``with LiveView(model, log, port=0) as view: view.url`` serves it on a free
    port; :meth:`start` and :meth:`close` do the same by hand.  Events already in
    the log are shown; every later one is pushed to every open page.
    """

    title = "live view"
    assets = {
        "app.js": "text/javascript",
        "timeline.js": "text/javascript",
        "style.css": "text/css",
        "timeline.css": "text/css",
    }

    def __init__(
        self,
        model: Model,
        log: EventLog,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        *,
        event_limit: int = EVENT_LIMIT,
    ) -> None:
        super().__init__("mbd.web", host, port, queue_limit=event_limit)
        self.model = model
        self.log = log
        self.state = ViewState(model, event_limit=event_limit)
        self._event_limit = event_limit
        self._svg = graph_svg(model).encode()
        self._unsubscribe: Callable[[], None] | None = None
        self._backfilled: set[int] = set()

    def close(self) -> None:
        """Stop serving, close every page's stream, join the thread."""
        if self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None
        super().close()

    def routes(self, app: web.Application) -> None:
        app.router.add_get("/graph.svg", self._graph)
        app.router.add_get("/api/state", self._api_state)

    def started(self, loop: asyncio.AbstractEventLoop) -> None:
        def hand_over(event: Event) -> None:  # on the supervisor's thread: only enqueue
            loop.call_soon_threadsafe(self._dispatch, event)

        # every later event through the loop, then the events already logged (an event
        # logged in between is in both: the hand-over skips what the backfill took)
        self._unsubscribe = self.log.subscribe(hand_over)
        backfill = self.log.events()
        self._backfilled = {id(e) for e in backfill}
        self.state.extend(backfill)

    def snapshot(self) -> dict[str, object]:
        return self.state.snapshot()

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
        self.broadcast("update", message)

    # -- handlers ------------------------------------------------------------------------
    async def _graph(self, request: web.Request) -> web.Response:
        return web.Response(body=self._svg, content_type="image/svg+xml", headers=SECURITY_HEADERS)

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
        return self.json_response(snapshot)

    def state_at(self, moment: float) -> ViewState:
        """The view as it was at ``moment``, rebuilt from the events the log still holds."""
        past = ViewState(self.model, event_limit=self._event_limit)
        past.extend(e for e in self.log.events() if e.at <= moment)
        return past
