"""Test helper: the model's own observers (mbd.observers.monitor.Monitor) watching one running stack."""

from __future__ import annotations

import threading
import time
from typing import Callable

from mbd.models.model import Model
from mbd.observers.monitor import Monitor
from mbd.observers.session import open_session
from mbd.robot.predictions import observers_for_stack

__all__ = ["Watch"]


class Watch:
    """Runs the model's observers against the stack at ``endpoint`` in a thread of the test."""

    def __init__(self, model: Model, endpoint: str) -> None:
        self.session = open_session(connect=[endpoint])
        self.monitor = Monitor(observers_for_stack(model, endpoint), tick=0.02)
        self.monitor.setup(self.session)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.monitor.run, kwargs={"stop": self._stop}, daemon=True)
        self._thread.start()

    def snapshot(self) -> dict[str, bool | None]:
        return dict(self.monitor.values)

    def wait_for(self, holds: Callable[[dict[str, bool | None]], bool], timeout: float) -> dict[str, bool | None]:
        """Poll until ``holds(snapshot)``; return the last snapshot either way."""
        deadline = time.monotonic() + timeout
        values = self.snapshot()
        while time.monotonic() < deadline:
            values = self.snapshot()
            if holds(values):
                return values
            time.sleep(0.05)
        return values

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.monitor.shutdown()
        self.session.close()

    def __enter__(self) -> Watch:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
