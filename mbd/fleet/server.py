"""The fleet page: every robot's health, phase, last diagnosis, repairs and findings, live.

A :class:`~mbd.web.page.PageServer` as the live view is (aiohttp on its own loop in
one thread, read-only routes, its own ``Host`` only, server-sent events, no CDN), fed
by a :class:`~mbd.fleet.watch.FleetWatch`:

- ``/``: the page (``static/fleet.html``), its script and styles under ``/static/``;
- ``/api/fleet``: every robot's record once, as JSON (``{"robots": [...]}``);
- ``/events``: ``text/event-stream``: a ``snapshot`` message, then one ``robot``
  message per change (the robot's record, as ``mbd fleet --format json`` prints it).

Each robot whose supervisor serves a live view (``mbd supervise --http``) links to
it.  Served on loopback only, as the live view is (no authentication).
"""

from __future__ import annotations

import asyncio
import time
from typing import Any

from aiohttp import web

from mbd.fleet.state import RobotView
from mbd.fleet.watch import FleetWatch
from mbd.web.page import MAX_CLIENTS, PageServer

__all__ = ["FleetPage", "MAX_CLIENTS", "QUEUE_LIMIT"]

#: Messages queued per page before a page that fell behind is disconnected (it reconnects).
QUEUE_LIMIT = 1000


class FleetPage(PageServer):
    """The fleet page of one watch; ``start()`` serves it, ``close()`` stops; :attr:`url`."""

    title = "fleet page"
    index = "fleet.html"
    assets = {"fleet.js": "text/javascript", "fleet.css": "text/css"}

    def __init__(self, watch: FleetWatch, host: str = "127.0.0.1", port: int = 0) -> None:
        super().__init__("mbd.fleet", host, port, queue_limit=QUEUE_LIMIT)
        self.watch = watch
        self._records: dict[str, dict[str, Any]] = {}

    def routes(self, app: web.Application) -> None:
        app.router.add_get("/api/fleet", self._api)

    def started(self, loop: asyncio.AbstractEventLoop) -> None:
        def hand_over(view: RobotView, at: float) -> None:  # on the watch's thread: only enqueue
            loop.call_soon_threadsafe(self._dispatch, view.to_json(at))

        self.watch.subscribe(hand_over)
        now = time.time()
        for view in self.watch.robots():
            self._records.setdefault(view.robot, view.to_json(now))

    def _dispatch(self, record: dict[str, Any]) -> None:
        self._records[record["robot"]] = record
        self.broadcast("robot", record)

    def snapshot(self) -> dict[str, Any]:
        return {"robots": [self._records[name] for name in sorted(self._records)], "at": time.time()}

    async def _api(self, request: web.Request) -> web.Response:
        return self.json_response(self.snapshot())
