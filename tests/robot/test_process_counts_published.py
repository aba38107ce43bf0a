"""The launcher's process counts: published only while someone subscribes, and read by the hub's observers.

The publishing thread of :class:`mbd.robot.launcher.stack.Stack` on a real Zenoh session with
a real child process; and which process observers the hub's agent lets read those counts
(:func:`mbd.robot.launcher.observing.launcher_counted`).
"""

from __future__ import annotations

import json
import sys
import threading
import time
from typing import Any

import pytest

import mbd.robot.launcher.stack as stack_module
from mbd.models.reader import load_model
from mbd.observers.session import free_endpoint, open_session
from mbd.repair.launch import LaunchSpec
from mbd.repair.local_process import LocalProcessControl
from mbd.repair.stack import new_identity
from mbd.robot.keys import PROCESSES_KEY
from mbd.robot.launcher.observing import launcher_counted
from mbd.robot.launcher.stack import Stack


@pytest.mark.live
def test_counts_are_read_and_sent_only_while_a_subscriber_matches(monkeypatch):
    passes: list[float] = []
    counts = stack_module._counts

    def counted(watch):
        passes.append(time.monotonic())
        return counts(watch)

    monkeypatch.setattr(stack_module, "_counts", counted)
    endpoint = free_endpoint()
    hub = open_session(listen=[endpoint])
    control = LocalProcessControl([LaunchSpec("A", (sys.executable, "-c", "import time; time.sleep(600)"))])
    stack = Stack.__new__(Stack)  # the publishing thread alone, on a session of its own
    stack.session, stack.control, stack.identity = hub, control, new_identity()
    stack._publishing, stack._count_watch = threading.Event(), None
    thread = threading.Thread(target=stack._publish_processes, daemon=True)
    other = open_session(connect=[endpoint])
    try:
        control.start("A")
        thread.start()
        time.sleep(1.5)
        assert passes == []  # nobody listens: the process table is not even read
        received: list[dict[str, Any]] = []
        subscriber = other.declare_subscriber(
            PROCESSES_KEY, lambda s: received.append(json.loads(s.payload.to_bytes()))
        )
        deadline = time.monotonic() + 10
        while len(received) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(received) >= 2
        assert received[-1]["components"]["A"]["processes"] == 1
        assert received[-1]["components"]["A"]["expected"] == 1
        subscriber.undeclare()
        time.sleep(1.5)  # the matching status follows the undeclaration
        settled = len(passes)
        time.sleep(1.5)
        assert len(passes) == settled  # no one listens again: no more passes
    finally:
        stack._publishing.set()
        thread.join(5)
        control.close()
        other.close()
        hub.close()


MODEL = """<model name="counted" format="1">
  <component name="A" processes="1"/>
  <component name="B" processes="1"/>
  <component name="C" processes="1"/>
  <launch component="A" command="sleep 100"/>
  <launch component="B" command="sleep 200"/>
  <observer kind="processes" component="A"/>
  <observer kind="processes" component="B" pattern="sleep 2"/>
  <observer kind="processes" component="C" pattern="sleep 3"/>
  <observer kind="processes" component="A" count="1" grace-ms="0"/>
</model>
"""


def test_only_process_observers_that_count_as_the_launcher_does_read_its_counts(tmp_path):
    path = tmp_path / "counted.xml"
    path.write_text(MODEL)
    model = load_model(path)
    counted = launcher_counted(model)
    keys = {
        (d.attributes.get("kind"), d.attributes.get("component")): d.attributes.get("status-key")
        for d in counted.observers
    }
    assert keys[("processes", "A")] == PROCESSES_KEY  # launched, counted as the launcher counts
    assert keys[("processes", "B")] is None  # a pattern of its own: the process table
    assert keys[("processes", "C")] is None  # not launched: the launcher has no count
    assert [d.attributes for d in counted.observers][1:3] == [d.attributes for d in model.observers][1:3]
    assert counted.observers[3].attributes == {**model.observers[3].attributes, "status-key": PROCESSES_KEY}
