"""Carrying a campaign out: inject each episode's faults, wait for the repair, snapshot what happened.

The campaign runs on its own stack (the robot stack of ``mbd demo``: ``mbd robot``
and a separate ``mbd supervise`` sharing its state folder, so its credentials, both
dying with the campaign) or, with ``connect``, on a stack and supervisor a user
already runs.  For each episode (:mod:`mbd.robot.campaign.draw`) it takes a snapshot of
the process table, injects the faults (:func:`mbd.robot.faults.inject`; the supervisor's
death is a SIGKILL followed by a new supervisor started with the same command line),
then waits, up to the per-fault timeout, until every fault is handled in the event
log (repaired, acted on, or reported as a finding, which it then clears as a person
would: the obstacle taken away) and the supervisor calls the stack healthy, steadily,
for ``hold`` seconds.  Then it takes a second snapshot.  The verdict of each fault is
computed afterwards (:mod:`mbd.robot.campaign.report`) from the event log file, the
history file and the snapshots; the supervisor's health answer only paces the run.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence, cast

import psutil
from rich.console import Console

from mbd.errors import StackUnavailableError, UsageError
from mbd.events import (
    Action,
    Event,
    Finding,
    Observation,
    Recovered,
    Repair,
    RepairStarted,
    Started,
    event_from_json,
)
from mbd.models.model import Model
from mbd.models.reader import load_model
from mbd.repair.launch import LaunchSpec, parse_launch_specs
from mbd.repair.local_process import popen_dying_with_parent
from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.campaign.draw import HARDWARE_KINDS, SUPERVISOR, Episode, Fault
from mbd.robot.campaign.table import ProcessTable, Snapshot
from mbd.robot.faults import inject
from mbd.robot.transport import open_client

__all__ = [
    "Campaign",
    "EpisodeRecord",
    "EventTail",
    "Injection",
    "MOTION_WAIT",
    "PERSON_CLEARS",
    "handled_by",
    "motion_atoms",
    "recovery_after",
]

#: Faults a person ends once the supervisor reported them (the obstacle taken away).
PERSON_CLEARS = frozenset({"blocked", "dead-motor", "carried"})
#: How long a hardware fault waits for the robot to drive (seconds).
MOTION_WAIT = 60.0


def motion_atoms(model: Model) -> list[str]:
    """The observed atoms of the model's motors (``drive_command(m)``): a hung encoder or an
    obstacle shows only while the motors are commanded (seed Section 7.3), so a hardware
    fault is injected once these are true."""
    motors = {c.name for c in model.components.values() if c.type == "motor"}
    atoms = [str(d.attributes.get("atom", "")) for d in model.observers if d.attributes.get("kind") == "value"]
    return [a for a in atoms if any(a.endswith(f"({m})") for m in motors)]


class EventTail:
    """The supervisor's event log file, read as it grows (a torn last line waits for its end)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0
        self.events: list[Event] = []
        self.bad_lines = 0

    def poll(self) -> list[Event]:
        try:
            with open(self.path, "rb") as handle:
                size = os.fstat(handle.fileno()).st_size
                if size < self.offset:  # rotated: the new file from its start
                    self.offset = 0
                handle.seek(self.offset)
                data = handle.read()
        except FileNotFoundError:
            return []
        end = data.rfind(b"\n")
        if end < 0:
            return []
        self.offset += end + 1
        fresh: list[Event] = []
        for line in data[: end + 1].decode("utf-8", errors="replace").splitlines():
            if not line.strip():
                continue
            try:
                fresh.append(event_from_json(line, str(self.path)))
            except Exception:
                self.bad_lines += 1
        self.events.extend(fresh)
        return fresh


@dataclass
class Injection:
    """One fault as injected: when (Unix seconds), and what the campaign noted."""

    fault: Fault
    at: float
    notes: list[str] = field(default_factory=list)
    old_pid: int = 0  # the supervisor killed (supervisor faults)
    cleared_at: float | None = None


@dataclass
class EpisodeRecord:
    """What one episode did: its injections, the snapshots around it and when it ended."""

    index: int
    episode: Episode
    injections: list[Injection]
    before: Snapshot
    after: Snapshot
    snapshot_at: float
    ended_at: float
    healthy_at: float | None
    timed_out: bool
    notes: list[str] = field(default_factory=list)


def handled_by(injection: Injection, events: Sequence[Event]) -> Event | None:
    """The event of the log that shows this fault handled (None: not yet).

    A software fault: a ``repair`` (repaired or completed) after it that started its
    target; a hung encoder: the ``action`` on it; an environment fault: the ``finding``
    naming it; the supervisor's death: a new supervisor's ``started``."""
    fault, since = injection.fault, injection.at
    for event in events:
        if event.at < since:
            continue
        if fault.kind == SUPERVISOR:
            if isinstance(event, Started) and event.pid != injection.old_pid:
                return event
        elif fault.kind == "encoder-hang":
            if isinstance(event, Action) and event.component == fault.target and event.outcome == "done":
                return event
        elif fault.kind in HARDWARE_KINDS or fault.kind in PERSON_CLEARS:
            if isinstance(event, Finding) and any(fault.target in d for d in event.diagnoses):
                return event
        elif isinstance(event, Repair) and event.outcome in ("repaired", "completed") and fault.target in event.started:
            return event
    return None


def recovery_after(injections: Sequence[Injection], events: Sequence[Event]) -> Event | None:
    """The ``recovered`` event (or a new supervisor's ``started``) that follows, in the log, the
    last event handling one of ``injections``, and any clearing of them (None: not yet).

    The log's order counts, not the stamps: a ``recovered`` event is stamped with the
    time of the picture that agreed with the model again, which can be a little before
    the end of the repair whose ``repair`` event precedes it."""
    acts = [handled_by(i, events) for i in injections if i.fault.kind != SUPERVISOR]
    if not acts or any(a is None for a in acts):
        return None
    position = max(next(n for n, e in enumerate(events) if e is a) for a in acts)
    cleared = max((i.cleared_at or 0.0 for i in injections), default=0.0)
    for event in events[position + 1 :]:
        if isinstance(event, (Recovered, Started)) and event.at >= cleared:
            return event
    return None


def lift_budgets(model_path: Path, folder: Path) -> Path:
    """A copy of the model whose restart budgets are lifted (100,000 restarts), in ``folder``."""
    text = model_path.read_text(encoding="utf-8")
    lifted = re.sub(r'(<budget\b[^>]*\brestarts=")\d+(")', r"\g<1>100000\2", text)
    target = folder / model_path.name
    target.write_text(lifted, encoding="utf-8")
    try:
        load_model(target)
    except Exception as error:
        raise UsageError(
            f"cannot lift the restart budgets of {model_path} in a copy ({error}); use --budgets keep"
        ) from None
    return target


class Campaign:
    """One campaign on one stack; a context manager that leaves nothing it started running."""

    def __init__(
        self,
        model_path: Path,
        *,
        connect: str | None = None,
        events: Path | None = None,
        history: Path | None = None,
        fault_timeout: float = 120.0,
        hold: float = 1.0,
        prefix: str = "robot/supervisor",
        console: Console | None = None,
    ) -> None:
        self.console = console or Console(highlight=False)
        self.model_path = model_path
        self.model: Model = load_model(model_path)
        self.specs: list[LaunchSpec] = parse_launch_specs(self.model)
        self.motion = motion_atoms(self.model)
        self.connect = connect
        self.fault_timeout = fault_timeout
        self.hold = hold
        self.prefix = prefix
        self._tmp = tempfile.TemporaryDirectory(prefix="mbd-campaign-")
        self.dir = Path(self._tmp.name)
        self.events_path = events if events is not None else self.dir / "events.jsonl"
        self.history_path = history if history is not None else self.dir / "history.jsonl"
        self.tail = EventTail(self.events_path)
        self.demo: Any = None
        self.session: Any = None
        self.table: ProcessTable | None = None
        self.supervisor_pid = 0
        self._supervisor_command: tuple[list[str], str, dict[str, str]] | None = None
        self._restarted: list[subprocess.Popen[bytes]] = []
        self.t0 = time.monotonic()
        self.started_wall = time.time()

    # -- output ----------------------------------------------------------------------
    def say(self, text: str, style: str = "") -> None:
        stamp = f"[dim]{time.monotonic() - self.t0:8.2f}[/] "
        self.console.print(stamp + (f"[{style}]{text}[/]" if style else text))

    # -- life cycle ------------------------------------------------------------------
    def start(self) -> None:
        if self.connect is None:
            from mbd.robot.demo import Demo

            self.demo = Demo(self.model_path, console=self.console, workdir=self.dir)
            self.demo.events_path, self.demo.history_path = self.events_path, self.history_path
            self.demo.start()
            self.session = self.demo.session
            self.supervisor_pid = self.demo.supervisor.pid
            launcher = self.demo.stack.pid
        else:
            self.session = open_client(self.connect, role="operator")
            launcher = self._find_launcher()
            self.supervisor_pid = self._find_supervisor()
        self.table = ProcessTable(launcher, self.specs)
        try:
            process = psutil.Process(self.supervisor_pid)
            self._supervisor_command = (process.cmdline(), process.cwd(), dict(process.environ()))
        except psutil.Error as error:
            raise StackUnavailableError(
                f"cannot read the supervisor's command line (pid {self.supervisor_pid}): {error}"
            ) from None
        self.tail.poll()

    def _find_launcher(self) -> int:
        """The launcher's process: the parent of the components' processes (asked once, then psutil)."""
        control = ZenohProcessControl(self.session, timeout=10.0)
        for status in control.statuses():
            for pid in status.pids:
                try:
                    parent = psutil.Process(pid).parent()
                except psutil.Error:
                    continue
                if parent is not None:
                    return int(parent.pid)
        raise StackUnavailableError(
            "no component of the stack runs a process on this host: "
            "the campaign needs the stack's processes on its own host"
        )

    def _find_supervisor(self) -> int:
        """The running supervisor: the newest ``started`` event of its log whose process lives."""
        self.tail.poll()
        for event in reversed(self.tail.events):
            if isinstance(event, Started) and event.pid and psutil.pid_exists(event.pid):
                try:
                    if "supervise" in " ".join(psutil.Process(event.pid).cmdline()):
                        return event.pid
                except psutil.Error:
                    continue
        raise StackUnavailableError(
            f"no running supervisor wrote {self.events_path} (give --events the event log of the supervisor that runs)"
        )

    def close(self) -> None:
        if self.demo is not None:
            self.demo.close()
            self.demo = None
        else:
            if self.session is not None:
                self.session.close()
        self.session = None
        for process in self._restarted:  # only ours: the campaign's own supervisors
            if process.poll() is None and self.connect is None:
                process.kill()
                process.wait()
        self._tmp.cleanup()

    def __enter__(self) -> Campaign:
        try:
            self.start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the supervisor's verdict (only to pace the run) -----------------------------
    def healthy(self) -> bool:
        """The running supervisor's verdict (:func:`mbd.supervision.remote.supervisor_healthy`)."""
        from mbd.supervision.remote import supervisor_healthy

        return supervisor_healthy(self.session, self.prefix)

    def wait_healthy(self, deadline: float, until: Callable[[], bool] = lambda: True) -> float | None:
        """Wait until ``until()`` holds and the supervisor calls the stack healthy for ``hold``
        seconds; the Unix time it turned healthy, or None at the deadline."""
        since: float | None = None
        while time.monotonic() < deadline:
            self.tail.poll()
            if until() and self.healthy():
                since = since or time.time()
                if time.time() - since >= self.hold:
                    return since
            else:
                since = None
            time.sleep(0.1)
        return None

    # -- faults ----------------------------------------------------------------------
    def _inject(self, fault: Fault) -> Injection:
        if fault.kind == SUPERVISOR:
            return self._kill_supervisor()
        waited = self._wait_for_motion() if fault.kind in HARDWARE_KINDS else None
        at = time.time()
        injection = Injection(fault, at)
        if waited is False:
            injection.notes.append(
                f"the robot did not drive within {MOTION_WAIT:g} s before the injection "
                f"({', '.join(self.motion)} not true): the fault cannot show"
            )
        try:
            inject(fault.kind, fault.target, session=self.session)
        except (UsageError, StackUnavailableError) as error:
            injection.notes.append(f"injection failed: {error}")
        self.say(f"injected {fault.kind} {fault.target}", "bold yellow")
        return injection

    def _driving(self) -> bool:
        latest: dict[str, bool | None] = {}
        for event in self.tail.events:
            if isinstance(event, Observation) and event.atom in self.motion:
                latest[event.atom] = event.value
        return all(latest.get(a) is True for a in self.motion)

    def _wait_for_motion(self) -> bool | None:
        """Wait until the robot drives (None: the model observes no motor)."""
        if not self.motion:
            return None
        deadline = time.monotonic() + MOTION_WAIT
        while time.monotonic() < deadline:
            self.tail.poll()
            if self._driving():
                return True
            time.sleep(0.1)
        return False

    def _kill_supervisor(self) -> Injection:
        old = self.supervisor_pid
        at = time.time()
        injection = Injection(Fault(SUPERVISOR, SUPERVISOR), at, old_pid=old)
        try:
            os.kill(old, signal.SIGKILL)
        except ProcessLookupError:
            injection.notes.append(f"the supervisor (pid {old}) was already gone")
        self._reap(old)
        self.say(f"SIGKILL to the supervisor (pid {old})", "bold yellow")
        self._start_supervisor(injection)
        return injection

    def _reap(self, pid: int) -> None:
        process = self.demo.supervisor if self.demo is not None else None
        for popen in ([process] if process is not None else []) + self._restarted:
            if popen.pid == pid:
                popen.wait()
                return
        try:
            psutil.Process(pid).wait(timeout=10)
        except (psutil.NoSuchProcess, psutil.TimeoutExpired):
            pass

    def _start_supervisor(self, injection: Injection) -> None:
        assert self._supervisor_command is not None
        argv, cwd, env = self._supervisor_command
        log = open(self.dir / f"supervisor-{len(self._restarted) + 1}.log", "ab")
        try:
            if self.connect is None:  # the campaign's own supervisor dies with it
                popen = popen_dying_with_parent(
                    argv,
                    cwd=cwd,
                    env=env,
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                    stderr=log,
                    start_new_session=True,
                )
                self.demo.supervisor = popen
            else:  # the user's supervisor, replaced: it keeps running after the campaign
                popen = subprocess.Popen(
                    argv,
                    cwd=cwd,
                    env=env,
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                    stderr=log,
                    start_new_session=True,
                )
        finally:
            log.close()
        self._restarted.append(popen)
        self.supervisor_pid = popen.pid
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            self.tail.poll()
            if any(isinstance(e, Started) and e.pid == popen.pid for e in self.tail.events):
                self.say(f"a new supervisor is up (pid {popen.pid})", "green")
                return
            if popen.poll() is not None:
                break
            time.sleep(0.05)
        injection.notes.append(f"the new supervisor (pid {popen.pid}) did not start within 60 s")

    def _wait_event(self, test: Callable[[Event], bool], deadline: float) -> Event | None:
        seen = 0
        while time.monotonic() < deadline:
            self.tail.poll()
            for event in self.tail.events[seen:]:
                if test(event):
                    return event
            seen = len(self.tail.events)
            time.sleep(0.02)
        return None

    # -- one episode -----------------------------------------------------------------
    def run_episode(self, index: int, episode: Episode) -> EpisodeRecord:
        assert self.table is not None
        self.tail.poll()
        before = self.table.snapshot()
        snapshot_at = time.time()
        budget = self.fault_timeout * len(episode.faults)
        deadline = time.monotonic() + budget
        notes: list[str] = []
        self.say(f"episode {index + 1} ({episode.mode}): " + ", ".join(f.text() for f in episode.faults), "bold")
        injections: list[Injection] = []
        if episode.mode in ("during-repair", "supervisor-mid-repair"):
            first = self._inject(episode.faults[0])
            injections.append(first)
            began = self._wait_event(lambda e: isinstance(e, RepairStarted) and e.at >= first.at, deadline)
            if began is None:
                notes.append("the first fault's repair never began")
            else:
                ended = any(
                    isinstance(e, Repair) and e.attempt == cast(RepairStarted, began).attempt for e in self.tail.events
                )
                if ended:
                    notes.append("the first repair had ended when the second fault came")
            injections.append(self._inject(episode.faults[1]))
        else:
            injections.extend(self._inject(f) for f in episode.faults)

        def handled() -> bool:
            events = self.tail.events
            done = True
            for injection in injections:
                event = handled_by(injection, events)
                if event is None:
                    done = False
                    continue
                if injection.fault.kind in PERSON_CLEARS and injection.cleared_at is None:
                    inject(injection.fault.kind, injection.fault.target, session=self.session, on=False)
                    injection.cleared_at = time.time()
                    self.say(f"{injection.fault.kind} {injection.fault.target} cleared (as a person would)")
            if not done:
                return False
            if all(i.fault.kind == SUPERVISOR for i in injections):
                return True
            return recovery_after(injections, events) is not None

        healthy_at = self.wait_healthy(deadline, handled)
        timed_out = healthy_at is None
        if timed_out:
            notes.append(f"not handled and healthy within {budget:g} s")
            self.say(f"episode {index + 1}: not recovered within {budget:g} s", "bold red")
            for injection in injections:  # what a person would switch off, so the next episode starts clean
                if injection.fault.kind in PERSON_CLEARS and injection.cleared_at is None:
                    try:
                        inject(injection.fault.kind, injection.fault.target, session=self.session, on=False)
                    except Exception:
                        pass
            self.wait_healthy(time.monotonic() + 60.0)
        else:
            self.say(f"episode {index + 1}: healthy again", "green")
        self.tail.poll()
        after = self.table.snapshot()
        return EpisodeRecord(
            index, episode, injections, before, after, snapshot_at, time.time(), healthy_at, timed_out, notes
        )

    def run(self, schedule: Sequence[Episode], stop: Callable[[], bool] = lambda: False) -> list[EpisodeRecord]:
        """Every episode in turn, the stack healthy before each."""
        records: list[EpisodeRecord] = []
        if self.wait_healthy(time.monotonic() + 120.0) is None:
            raise StackUnavailableError("the stack did not become healthy within 120 s")
        self.say("stack healthy: the campaign begins", "green")
        for index, episode in enumerate(schedule):
            if stop():
                break
            records.append(self.run_episode(index, episode))
        self.tail.poll()
        return records
