"""``mbd demo``: the simulated robot, the supervisor and a scripted run of faults, live.

CONTRACTS.md section 5.  The run starts the whole stack (every service its own
process, Zenoh on loopback, the CAN bus over socketcand), the model's observers
on a Zenoh session of their own, and the supervisor (:mod:`mbd.supervisor`)
whose repair executor stops and starts components through the launcher's Zenoh
queryables, as a supervisor on another host would.  Once the stack is healthy
it injects faults, one at a time, and waits for each to be detected,
diagnosed and repaired.  What the supervisor sees, concludes and does is
printed as it happens and, with ``--report FILE``, written as JSON.

Without ``--fault`` the script is the seed's experiments (Section 6.5): a
deadlocked MO, a killed LASER, a killed WM, a deadlocked CAN; then a hardware
case of Section 7.3 (the robot blocked by an obstacle), which is a finding for
the planner, not a restart.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import psutil
from rich.console import Console

from mbd.errors import UsageError
from mbd.security import check_endpoint, resolve_security, use_security_file
from mbd.models.reader import load_model
from mbd.repair.executor import RepairEvent, RepairExecutor
from mbd.repair.history import RepairHistory, atomic_write_text
from mbd.repair.policy import parse_policy
from mbd.supervisor import MONITORING, Supervisor, SupervisorEvent
from observers.monitor import Monitor
from robot.faults import FAULT_KINDS, HARDWARE_FAULTS, inject
from robot.launcher.remote import RemoteProcessControl
from robot.launcher.stack import DEFAULT_MODEL, Stack
from robot.predictions import observers_for_stack
from robot.timeline import Timeline, draw_timeline
from robot.transport import open_client, stack_endpoint

__all__ = ["register", "run", "Demo", "DEFAULT_SCRIPT", "parse_fault"]

#: The scripted run without --fault: the seed's experiments, then a hardware case.
DEFAULT_SCRIPT = (("deadlock", "MO"), ("kill", "LASER"), ("kill", "WM"), ("deadlock", "CAN"), ("blocked", "env"))


def parse_fault(text: str) -> tuple[str, str]:
    """``KIND:TARGET`` (``kill:MO``, ``deadlock:CAN``, ``blocked:env``) checked against the fault kinds."""
    kind, _, target = text.partition(":")
    if kind not in FAULT_KINDS or kind in ("clear", "sigcont"):
        raise argparse.ArgumentTypeError(f"unknown fault kind {kind!r} (known: {', '.join(k for k in FAULT_KINDS if k not in ('clear', 'sigcont'))})")
    if not target:
        raise argparse.ArgumentTypeError(f"fault {text!r} needs a target: KIND:TARGET")
    return kind, target


@dataclass
class Record:
    """What the report holds (CONTRACTS.md section 5)."""

    fault: dict[str, Any] | None = None
    faults: list[dict[str, Any]] = field(default_factory=list)
    detections: list[dict[str, Any]] = field(default_factory=list)
    diagnoses: list[dict[str, Any]] = field(default_factory=list)
    repairs: list[dict[str, Any]] = field(default_factory=list)
    findings: list[dict[str, Any]] = field(default_factory=list)
    recovered_at: float | None = None
    healthy: bool = False
    supervisor: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {
            "fault": self.fault,
            "detections": self.detections,
            "diagnoses": self.diagnoses,
            "repairs": self.repairs,
            "recovered_at": self.recovered_at,
            "healthy": self.healthy,
            "supervisor": self.supervisor,
        }
        if len(self.faults) > 1 or self.findings:
            data["faults"] = self.faults
            data["findings"] = self.findings
        return data


class Demo:
    """One run: stack, observers, supervisor, faults.  Owns everything it starts."""

    def __init__(
        self,
        model_path: str | os.PathLike[str] = DEFAULT_MODEL,
        endpoint: str | None = None,
        stable_for: float = 5.0,
        settle_for: float = 3.0,
        tick: float = 0.05,
        console: Console | None = None,
        history_path: str | os.PathLike[str] | None = None,
    ) -> None:
        check_endpoint(stack_endpoint(endpoint), resolve_security(), "stack", listening=True)
        self.model_path = Path(model_path)
        self.model = load_model(self.model_path)
        self.policy = parse_policy(self.model)
        self.endpoint = endpoint
        self.stable_for = stable_for
        self.settle_for = settle_for
        self.tick = tick
        self.console = console or Console(highlight=False)
        self._tmp = tempfile.TemporaryDirectory(prefix="mbd-demo-")
        self.history = RepairHistory(history_path or Path(self._tmp.name) / "history.json")
        self.record = Record()
        self.t0 = time.monotonic()
        self.stack: Stack | None = None
        self.session: Any = None
        self.monitor: Monitor | None = None
        self.supervisor: Supervisor | None = None
        self.process = psutil.Process()
        self._stop = threading.Event()
        self._loop_cpu = 0.0  # CPU seconds of the supervisor's own loop (observers + diagnosis)
        self._loop_since = time.monotonic()
        self.changes: list[tuple[float, str, bool | None]] = []  # for the timing diagram

    # -- time and output -------------------------------------------------------------
    def now(self) -> float:
        return round(time.monotonic() - self.t0, 3)

    def say(self, text: str, style: str = "") -> None:
        stamp = f"[dim]{self.now():7.2f}[/] "
        self.console.print(stamp + (f"[{style}]{text}[/]" if style else text))

    # -- life cycle ------------------------------------------------------------------
    def start(self) -> None:
        self.say(f"starting the robot stack from {self.model_path.name}")
        self.stack = Stack(self.model_path, endpoint=self.endpoint)
        self.stack.start()
        self.say(f"stack up on {self.stack.endpoint}: {', '.join(self.stack.order)}", "green")
        self.session = open_client(self.stack.endpoint, role="supervisor", security=self.stack.security)
        # process observers match this stack's command lines only (its endpoint is in them)
        self.monitor = Monitor(observers_for_stack(self.model, self.stack.local_endpoint), tick=self.tick)
        self.monitor.setup(self.session)
        control = RemoteProcessControl(self.session)
        executor = RepairExecutor(control, self.policy, self.history, on_event=self._on_repair_event)
        self.supervisor = Supervisor(
            self.model, executor, history=self.history, stable_for=self.stable_for,
            settle_for=self.settle_for, on_event=self._on_event,
        )
        self.process.cpu_percent(None)  # start the process's CPU window
        self._loop_cpu = 0.0
        self._loop_since = time.monotonic()

    def close(self) -> None:
        if self.supervisor is not None:
            self.supervisor.close()
        if self.monitor is not None:
            self.monitor.shutdown()
        if self.session is not None:
            self.session.close()
            self.session = None
        if self.stack is not None:
            self.say("stopping the robot stack")
            self.stack.stop()
            self.stack = None
        self._tmp.cleanup()

    def __enter__(self) -> "Demo":
        try:
            self.start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def request_stop(self) -> None:
        self._stop.set()

    # -- events ----------------------------------------------------------------------
    def _on_repair_event(self, event: RepairEvent) -> None:
        what = f"{event.kind} {event.component}" if event.component else event.kind
        self.say(f"    repair: {what} {event.detail}".rstrip(), "cyan")

    def _on_event(self, event: SupervisorEvent) -> None:
        at = self.now()
        data = event.data
        if event.kind == "detection":
            self.record.detections.append({"at": at, "observations": data["observations"]})
            shown = ", ".join(f"{k}={str(v).lower()}" for k, v in data["observations"].items())
            self.say(f"detected: {shown or 'observations contradict the model'}", "yellow")
        elif event.kind == "diagnosis":
            self.record.diagnoses.append({"at": at, "diagnoses": data["diagnoses"], "seconds": data["seconds"]})
            shown = " or ".join("{" + ", ".join(d) + "}" for d in data["diagnoses"])
            self.say(f"diagnosis: {shown}  ({float(data['seconds']) * 1000:.2f} ms)", "bold red")
        elif event.kind == "plan":
            self.say(f"repair plan: stop {' '.join(data['stop_order'])}, start {' '.join(data['start_order'])}")
            self._repair_started = at
        elif event.kind == "repair":
            entry = {"at": getattr(self, "_repair_started", at), "stopped": data.get("stopped", []),
                     "started": data.get("started", []), "done_at": at, "outcome": data.get("outcome")}
            self.record.repairs.append(entry)
            self.say(f"repair {data.get('outcome')}: stopped {' '.join(entry['stopped'])}, "
                     f"started {' '.join(entry['started'])}", "cyan")
        elif event.kind == "finding":
            self.record.findings.append({"at": at, "diagnoses": data["diagnoses"]})
            self.say("finding for the planner: nothing to restart (" +
                     " or ".join("{" + ", ".join(d) + "}" for d in data["diagnoses"]) + ")", "magenta")
        elif event.kind == "recovered":
            self.record.recovered_at = at
            self.say("recovered: the observations agree with the model again", "bold green")
        elif event.kind == "no-diagnosis":
            self.say("no diagnosis explains the observations", "red")

    # -- the loop --------------------------------------------------------------------
    def pump(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Run observers and supervisor for up to ``seconds``; True if ``until`` became true."""
        assert self.monitor is not None and self.supervisor is not None
        end = time.monotonic() + seconds
        while time.monotonic() < end and not self._stop.is_set():
            cpu = time.thread_time()
            changes = self.monitor.step()
            self.supervisor.update(self.monitor.known())
            if changes:
                at = self.now()
                self.changes.extend((at, change.atom, change.value) for change in changes)
            self._loop_cpu += time.thread_time() - cpu
            for problem in self.monitor.new_problems():
                self.say(f"observer problem: {problem}", "red")
            if until is not None and until():
                return True
            time.sleep(self.tick)
        return False

    def observations_correct(self) -> bool:
        """Every observer atom known, the software ones true, and no contradiction with the model."""
        assert self.monitor is not None and self.supervisor is not None
        values = self.monitor.values
        if any(v is None for v in values.values()):
            return False
        if any(v is False for a, v in values.items() if a.startswith("correct")):
            return False
        return self.supervisor.diagnoser.consistent(self.monitor.known(), validated=True)

    def healthy(self) -> bool:
        """Observations correct and every component running its expected processes."""
        assert self.stack is not None
        return self.observations_correct() and self.stack.healthy()

    def wait_healthy(self, seconds: float) -> bool:
        return self.pump(seconds, self.healthy)

    def inject(self, kind: str, target: str) -> None:
        assert self.session is not None
        at = self.now()
        inject(kind, target, session=self.session)
        entry = {"kind": kind, "target": target, "at": at}
        self.record.faults.append(entry)
        if self.record.fault is None:
            self.record.fault = entry
        self.say(f"injected fault: {kind} {target}", "bold yellow")

    def clear_hardware(self) -> None:
        assert self.session is not None
        inject("clear", "", session=self.session)
        self.say("hardware and environment faults cleared")

    def run_fault(self, kind: str, target: str, deadline: float) -> bool:
        """Inject one fault and wait for its repair (or finding) and a healthy stack again."""
        assert self.supervisor is not None
        repairs, findings = len(self.record.repairs), len(self.record.findings)
        self.record.recovered_at = None
        self.inject(kind, target)
        left = deadline - time.monotonic()
        if kind in HARDWARE_FAULTS:
            self.pump(left, lambda: len(self.record.findings) > findings or len(self.record.repairs) > repairs)
            self.clear_hardware()
            return self.pump(max(0.0, deadline - time.monotonic()), self.healthy)

        def recovered() -> bool:
            return (
                len(self.record.repairs) > repairs
                and self.record.recovered_at is not None
                and self.supervisor is not None
                and self.supervisor.phase == MONITORING
                and self.healthy()
            )

        return self.pump(left, recovered)

    def timeline(self) -> Timeline:
        """What the run saw and did, for :func:`robot.timeline.draw_timeline`."""
        return Timeline(
            changes=list(self.changes), faults=list(self.record.faults), diagnoses=list(self.record.diagnoses),
            repairs=list(self.record.repairs), findings=list(self.record.findings), end=self.now(),
        )

    def finish(self) -> None:
        self.record.healthy = self.healthy()
        wall = max(1e-9, time.monotonic() - self._loop_since)
        self.record.supervisor = {
            # the supervisor's loop: evaluating observers, checking, diagnosing, planning
            "cpu_percent": round(100.0 * self._loop_cpu / wall, 2),
            "rss_mb": round(self.process.memory_info().rss / 2**20, 1),
            # the whole process, with Zenoh's threads and the stack's hub that routes every sample
            "process_cpu_percent": round(self.process.cpu_percent(None), 2),
        }
        state = "healthy" if self.record.healthy else "NOT healthy"
        self.say(f"end of run: {state}; supervisor {self.record.supervisor['cpu_percent']} % CPU, "
                 f"{self.record.supervisor['rss_mb']} MB", "bold green" if self.record.healthy else "bold red")


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "demo", help="run the simulated robot with the supervisor and a scripted run of faults",
        description="Start the robot stack, its observers and the supervisor, inject faults and watch them repaired.",
    )
    parser.add_argument("--fault", type=parse_fault, default=None, metavar="KIND:TARGET",
                        help="inject this one fault once the stack is healthy, wait for recovery, end")
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds at most")
    parser.add_argument("--report", default=None, metavar="FILE", help="write the run's report as JSON")
    parser.add_argument("--timeline", default=None, metavar="FILE",
                        help="draw the timing diagram of the run (.png, .svg or .pdf; needs matplotlib)")
    parser.add_argument("--model", default=str(DEFAULT_MODEL), help=argparse.SUPPRESS)
    parser.add_argument("--endpoint", default=None, help="Zenoh endpoint of the stack (default tcp/127.0.0.1:7447)")
    parser.add_argument("--security", metavar="FILE", default=None,
                        help="security file (default $MBD_SECURITY, else the stack's own credentials)")
    parser.add_argument("--stable", type=float, default=5.0, metavar="S",
                        help="seconds the observations must be stable before a diagnosis (seed: 5)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration must be positive, not {args.duration:g}")
    if args.stable < 0:
        raise UsageError("--stable must be 0 or more")
    for option, value in (("report", args.report), ("timeline", args.timeline)):
        if value is not None and not Path(value).resolve().parent.is_dir():
            raise UsageError(f"cannot write the {option}: folder {Path(value).resolve().parent} does not exist")
    if args.timeline is not None and Path(args.timeline).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise UsageError(f"--timeline {args.timeline!r}: the file name must end in .png, .svg or .pdf")
    script = [args.fault] if args.fault else list(DEFAULT_SCRIPT)
    duration = args.duration if args.duration is not None else 60.0 + 45.0 * len(script)
    started = time.monotonic()
    deadline = started + duration
    use_security_file(args.security)
    demo = Demo(args.model, endpoint=args.endpoint, stable_for=args.stable)
    previous = {sig: signal.signal(sig, lambda *_: demo.request_stop()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        known = set(demo.model.components)
        for kind, target in script:
            if kind not in HARDWARE_FAULTS and target not in known:
                raise UsageError(f"fault target {target!r} is not a component of the model")
        with demo:
            if not demo.wait_healthy(max(1.0, min(40.0, deadline - time.monotonic()))):
                demo.say("the stack did not become healthy in time", "red")
            else:
                demo.say("stack healthy: every observation correct", "green")
                for kind, target in script:
                    if time.monotonic() >= deadline or demo._stop.is_set():
                        break
                    if not demo.run_fault(kind, target, deadline):
                        demo.say(f"no recovery from {kind} {target} within the run", "red")
                        break
                    demo.pump(1.0)
            demo.finish()
            if args.report is not None:
                atomic_write_text(Path(args.report), json.dumps(demo.record.to_json(), indent=2) + "\n")
            if args.timeline is not None:
                draw_timeline(demo.timeline(), args.timeline, "mbd demo: " + ", ".join(f"{k} {t}" for k, t in script))
                demo.say(f"timing diagram written to {args.timeline}")
            ok = demo.record.healthy
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0 if ok else 1
