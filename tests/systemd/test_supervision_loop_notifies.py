"""The supervision loop speaks sd_notify: ready once every observer reported, the phase as
status, and watchdog pings from the loop itself, so a wedged loop stops them."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from mbd.events import EventLog
from mbd.models.reader import load_model
from mbd.supervision.loop import SupervisorLoop
from mbd.supervision.supervisor import Supervisor
from mbd.systemd.notify import Notifier

from .listener import NotifySocket

MODEL = """<model name="two" format="1">
  <component name="a"><output connection="x"/></component>
  <component name="b"><output connection="y"><input connection="x"/></output></component>
</model>"""


class Change:
    def __init__(self, atom: str, value: bool | None) -> None:
        self.atom, self.value = atom, value


class Source:
    """Two observers: x reports at once, y only when told; ``block`` wedges ``step``."""

    def __init__(self) -> None:
        self.values: dict[str, bool] = {}
        self.block = threading.Event()
        self.release = threading.Event()
        self.blocked = threading.Event()
        self._sent: set[str] = set()

    def step(self, now: float | None = None) -> Sequence[Any]:
        if self.block.is_set():
            self.blocked.set()
            self.release.wait(30)
        self.values.setdefault("correct(x)", True)
        changes = [Change(a, v) for a, v in self.values.items() if a not in self._sent]
        self._sent |= {c.atom for c in changes}
        return changes

    def known(self) -> Mapping[str, bool]:
        return dict(self.values)

    def settle_times(self) -> Mapping[str, float]:
        return {"correct(x)": 0.1, "correct(y)": 0.1}

    def shutdown(self) -> None:
        pass


def test_ready_waits_for_every_observer_and_a_wedged_loop_stops_the_watchdog(tmp_path: Path) -> None:
    path = tmp_path / "two.xml"
    path.write_text(MODEL)
    model = load_model(path)
    listener = NotifySocket(tmp_path)
    source = Source()
    log = EventLog()
    notifier = Notifier(listener.path, 200_000)  # WatchdogSec=0.2 s: a ping every 0.1 s
    loop = SupervisorLoop(Supervisor(model, emit=log.append), source, log, tick=0.01, notifier=notifier)
    runner = threading.Thread(target=loop.run, kwargs={"duration": 60})
    runner.start()
    try:
        listener.wait_for("STATUS", "starting: waiting for the first report of correct(y)", timeout=10)
        time.sleep(0.3)
        assert listener.values("READY") == []  # y has not reported yet
        source.values["correct(y)"] = True
        listener.wait_for("READY", "1", timeout=10)
        assert "monitoring" in listener.values("STATUS")[-1]
        assert len(listener.times("WATCHDOG")) >= 2

        source.block.set()
        assert source.blocked.wait(10)
        time.sleep(0.1)  # a ping already on its way when the loop wedged
        wedged_at = time.monotonic()
        time.sleep(1.0)
        assert [t for t in listener.times("WATCHDOG") if t > wedged_at + 0.05] == []  # no ping while wedged
        source.block.clear()
        source.release.set()
        resumed = time.monotonic()
        end = resumed + 10
        while not any(t > resumed for t in listener.times("WATCHDOG")) and time.monotonic() < end:
            time.sleep(0.05)
        assert any(t > resumed for t in listener.times("WATCHDOG"))  # the pings come back with the loop
    finally:
        source.block.clear()
        source.release.set()
        loop.request_stop()
        runner.join(30)
        loop.close()
    assert listener.values("STOPPING") == ["1"]
    assert listener.values("STATUS")[-1] == "stopping: stop requested"
    notifier.close()
    listener.close()
