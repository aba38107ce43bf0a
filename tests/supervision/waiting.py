"""Waiting in the live supervision tests: poll a check until it holds or the time is up."""

from __future__ import annotations

import time
from typing import Any, Callable

__all__ = ["wait_for"]


def wait_for(check: Callable[[], Any], seconds: float, what: str, step: float = 0.05) -> Any:
    """The first true value of ``check()`` within ``seconds``; AssertionError naming ``what`` otherwise."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        value = check()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"timed out waiting for {what}")
