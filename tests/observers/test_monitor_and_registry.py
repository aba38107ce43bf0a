"""The monitor (merging, changes, disabling) and the entry-point registry."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from mbd.errors import ModelError
from mbd.models.model import Model
from mbd.observers.monitor import Change, Monitor, build_observers, conjunction
from mbd.observers.registry import STOCK_KINDS, load_registry
from mbd.testing import MockClock

from .observer_helpers import MODEL_FILE, declaration, robot_model

PLUGIN_SOURCE = '''
from mbd.observers.observer import Observer


class HeartbeatObserver(Observer):
    """A plugin kind: always true."""

    kind = "heartbeat"

    def __init__(self, declaration, model=None):
        super().__init__(declaration, model)
        self.atoms = self.single_atom("correct(Heartbeat)")

    def read(self, now):
        return {self.atoms[0]: True}


class RaisingObserver(Observer):
    """A plugin kind whose evaluation raises after its first reading."""

    kind = "flaky"

    def __init__(self, declaration, model=None):
        super().__init__(declaration, model)
        self.atoms = self.single_atom("correct(MotionDelta)")
        self.readings = 0

    def read(self, now):
        self.readings += 1
        if self.readings > 1:
            raise ZeroDivisionError("the plugin divided by zero")
        return {self.atoms[0]: True}


class ExplodingObserver(Observer):
    kind = "exploding"

    def __init__(self, declaration, model=None):
        raise RuntimeError("cannot configure")
'''


@pytest.fixture
def plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An installed distribution (a dist-info on sys.path) with good and broken plugins."""
    (tmp_path / "mbd_test_plugins.py").write_text(PLUGIN_SOURCE)
    info = tmp_path / "mbd_test_plugins-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mbd-test-plugins\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        textwrap.dedent(
            """\
            [mbd.observers]
            heartbeat = mbd_test_plugins:HeartbeatObserver
            flaky = mbd_test_plugins:RaisingObserver
            exploding = mbd_test_plugins:ExplodingObserver
            missing = mbd_test_no_such_module:Thing
            notakind = json:dumps
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_registry_holds_the_stock_kinds_without_problems() -> None:
    registry = load_registry()
    assert set(STOCK_KINDS) <= set(registry.kinds)
    assert not [p for p in registry.problems if "mbd_test" not in p]


def test_registry_disables_and_reports_plugins_that_fail_to_load(plugins: Path) -> None:
    registry = load_registry()
    assert "heartbeat" in registry.kinds and "flaky" in registry.kinds
    assert registry.broken == {"missing", "notakind"}
    assert any("'missing'" in p and "failed to load" in p for p in registry.problems)
    assert any("'notakind'" in p and "not an Observer subclass" in p for p in registry.problems)


def test_monitor_leaves_out_observers_of_a_broken_plugin_and_reports_them(plugins: Path) -> None:
    model = robot_model(
        declaration("heartbeat", 3),
        declaration("missing", 4),
        declaration("exploding", 5),
    )
    monitor = Monitor(model, clock=MockClock(100.0))
    assert [o.kind for o in monitor.observers] == ["heartbeat"]
    problems = monitor.new_problems()
    assert any(f"{MODEL_FILE}:4: observer of kind 'missing' left out" in p for p in problems)
    assert any(f"{MODEL_FILE}:5:" in p and "failed to configure" in p for p in problems)


def test_monitor_disables_an_observer_that_raises_and_goes_on(plugins: Path) -> None:
    clock = MockClock(100.0)
    model = robot_model(
        declaration("flaky", 3),
        declaration("heartbeat", 4),
    )
    monitor = Monitor(model, clock=clock)
    monitor.setup(None)
    first = monitor.step(clock.now)
    assert {c.atom: c.value for c in first} == {"correct(MotionDelta)": True, "correct(Heartbeat)": True}
    second = monitor.step(clock.advance(0.01))
    assert [(c.atom, c.value) for c in second] == [("correct(MotionDelta)", None)]
    assert "flaky:correct(MotionDelta)" in [o.name for o in monitor.disabled]
    assert any("ZeroDivisionError" in p and f"{MODEL_FILE}:3" in p for p in monitor.new_problems())
    assert monitor.step(clock.advance(0.01)) == []  # the host goes on
    assert monitor.values == {"correct(MotionDelta)": None, "correct(Heartbeat)": True}


def test_monitor_reports_the_conjunction_when_two_observers_yield_one_atom() -> None:
    clock = MockClock(100.0)
    model = robot_model(
        declaration("liveliness", component="MO", token="test/alive/MO", grace_ms="0"),
        declaration("processes", component="MO", pattern="no-such-process-anywhere", grace_ms="0"),
    )
    monitor = Monitor(model, clock=clock)
    monitor.setup(None)
    liveliness = monitor.observers[0]
    liveliness.notify("alive", "test/alive/MO")
    changes = monitor.step(clock.now)
    assert [(c.atom, c.value) for c in changes] == [("correct_processes(MO)", False)]
    assert monitor.known() == {"correct_processes(MO)": False}


def test_conjunction_is_three_valued_and() -> None:
    assert conjunction(True, True) is True
    assert conjunction(True, None) is None
    assert conjunction(None, False) is False
    assert conjunction(False, True) is False


def test_monitor_emits_each_change_once_with_time_since_setup() -> None:
    clock = MockClock(start=50.0)
    model = robot_model(declaration("periodic", connection="MotionDelta", period_ms="100", grace_ms="0"))
    monitor = Monitor(model, clock=clock)
    monitor.setup(None)
    observer = monitor.observers[0]
    observer.notify("sample")
    assert monitor.step(clock.advance(0.03125)) == [Change(0.03125, "correct(MotionDelta)", True)]
    assert monitor.step(clock.advance(0.03125)) == []
    assert monitor.step(clock.advance(0.125)) == [Change(0.1875, "correct(MotionDelta)", False)]
    assert Change(0.1875, "correct(tick)", False).as_json() == {
        "at": 0.188,
        "atom": "correct(tick)",
        "value": False,
    }


@pytest.mark.parametrize(
    "attributes, fragment",
    [
        ({}, "needs the attribute 'kind'"),
        ({"kind": "telepathy"}, "no observer kind 'telepathy'"),
        ({"kind": "periodic", "connection": "MotionDelta"}, "'period-ms'"),
    ],
)
def test_bad_observer_declarations_are_model_errors_at_their_line(attributes: dict[str, str], fragment: str) -> None:
    from mbd.models.model import Declaration, Location

    model = robot_model(Declaration("observer", attributes, location=Location(MODEL_FILE, 21)))
    with pytest.raises(ModelError, match=fragment) as caught:
        build_observers(model)
    assert str(caught.value).startswith(f"{MODEL_FILE}:21: ")


def _mixed_model() -> Model:
    return robot_model(
        declaration("periodic", 1, connection="MotionDelta", period_ms="40", grace_ms="100"),
        declaration("periodic", 2, connection="Odometry", period_ms="30", debounce="3", grace_ms="0"),
        declaration("calls", 3, connection="SetVelocity", period_ms="50", grace_ms="70"),
        declaration(
            "conditional",
            4,
            connection="MotionDelta",
            after="Odometry",
            within_ms="25",
            debounce="2",
            grace_ms="0",
            atom="correct(cond)",
        ),
        declaration(
            "value",
            5,
            connection="Odometry",
            atom="obs_move(v)",
            field="speed",
            threshold="0.5",
            hysteresis="0.1",
            stale_ms="60",
            debounce="2",
            grace_ms="0",
        ),
        declaration("liveliness", 6, component="MO", token="t/alive/MO", grace_ms="0"),
    )


@pytest.mark.parametrize("seed", range(40))
def test_lazy_monitor_reports_exactly_what_evaluating_everything_reports(seed: int) -> None:
    import random

    rng = random.Random(seed)
    clocks = MockClock(100.0), MockClock(100.0)
    monitors = [
        Monitor(_mixed_model(), clock=clocks[0], lazy=True),
        Monitor(_mixed_model(), clock=clocks[1], lazy=False),
    ]
    for monitor in monitors:
        monitor.setup(None)
    kinds = {
        "periodic": ["sample"],
        "calls": ["call"],
        "conditional": ["trigger", "response"],
        "value": ["sample"],
        "liveliness": ["alive", "gone"],
    }
    logs: list[list[tuple[float, str, bool | None]]] = [[], []]
    for _tick in range(300):
        step = rng.choice([0.005, 0.01, 0.01, 0.02])
        events = []
        for index, observer in enumerate(monitors[0].observers):
            if rng.random() < 0.15:
                kind = rng.choice(kinds[observer.kind])
                payload = b'{"speed": %.2f}' % rng.uniform(0.3, 0.7) if observer.kind == "value" else "t/alive/MO"
                events.append((index, kind, payload, rng.uniform(0, step)))
        for monitor, clock, log in zip(monitors, clocks, logs):
            start = clock.now
            for index, kind, payload, offset in events:
                monitor.observers[index].notify(kind, payload, at=start + offset)
            clock.now = start + step
            log.extend((c.at, c.atom, c.value) for c in monitor.step(clock.now))
    assert logs[0] == logs[1]
    assert len(logs[0]) > 5
