"""The supervisor's live view: a read-only page served beside ``mbd supervise --http``.

:mod:`mbd.web.state` turns the supervisor's events into what the page shows,
:mod:`mbd.web.graph` draws the component graph, :mod:`mbd.web.server` serves the
page and its server-sent events; the page's script and styles are package data
under ``static/`` (docs/live_view.md).
"""
