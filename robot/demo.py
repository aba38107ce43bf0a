"""``mbd demo``: the simulated robot, a separate supervisor process and a scripted run of faults.

docs/contracts.md section 5.  The run is three things, as on a robot: the stack
(``mbd robot``: the launcher holds the Zenoh router, the simulator, the CAN bus over
socketcand and every service as its own process), the supervisor daemon
(``mbd supervise``, in its own process, a client of the stack's router: killing
it leaves the stack running), and this script, which injects faults once the
supervisor calls the stack healthy and waits for each to be diagnosed and
repaired, or reported as a finding.  What the supervisor sees, concludes and does
is printed as it publishes it (``robot/supervisor/events``); the report
(``--report``) and the timing diagram (``--timeline``) are built from the
supervisor's event log file.

The script switches off only what a person would: an obstacle taken away, a dead
motor replaced, a carried robot put down; a fault the supervisor is meant to repair
is left to it.  The run is healthy only when every injected fault was diagnosed and
repaired or reported as a finding and the supervisor then calls the stack healthy
for as long as its slowest observer needs to report (seed Section 6.5's stable
window), so a laser that still sees a removed obstacle is waited for.

Without ``--fault`` the script is the seed's experiments (Section 6.5): a
deadlocked MO, a killed LASER, a killed WM, a deadlocked CAN; then a hardware case
of Section 7.3 (the robot blocked by an obstacle), a finding for the planner.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, cast

import psutil
from rich.console import Console
from rich.text import Text

from mbd.cli.common import Subcommands
from mbd.cli.event_lines import EventLines
from mbd.errors import StackUnavailableError, UsageError
from mbd.events import (
    Event,
    EventKind,
    Observation,
    Recovered,
    event_from_json,
    read_events,
)
from mbd.health import software_observations
from mbd.models.compiler import compile_model
from mbd.models.reader import load_model
from mbd.observers.session import free_port
from mbd.repair.history import atomic_write_text
from mbd.repair.local_process import popen_dying_with_parent
from mbd.robot.faults import FAULT_KINDS, HARDWARE_FAULTS, inject
from mbd.robot.launcher.stack import DEFAULT_MODEL
from mbd.robot.transport import open_client
from mbd.security import add_security_options, check_endpoint, resolve_security, use_security_file
from mbd.supervision.report import build_report, handled

if TYPE_CHECKING:
    import zenoh

__all__ = ["register", "run", "Demo", "DEFAULT_SCRIPT", "parse_fault", "PERSON_CLEARS"]

#: The scripted run without --fault: the seed's experiments, then a hardware case.
DEFAULT_SCRIPT = (("deadlock", "MO"), ("kill", "LASER"), ("kill", "WM"), ("deadlock", "CAN"), ("blocked", "env"))

#: Faults a person ends once the supervisor reported them (the obstacle taken away,
#: the motor replaced, the robot put down); every other fault is the supervisor's to repair.
PERSON_CLEARS = frozenset({"blocked", "dead-motor", "carried"})

SUPERVISOR_PREFIX = "robot/supervisor"


def parse_fault(text: str) -> tuple[str, str]:
    """``KIND:TARGET`` (``kill:MO``, ``deadlock:CAN``, ``blocked:env``) checked against the fault kinds."""
    kind, _, target = text.partition(":")
    if kind not in FAULT_KINDS or kind in ("clear", "sigcont"):
        raise argparse.ArgumentTypeError(
            f"unknown fault kind {kind!r} (known: {', '.join(k for k in FAULT_KINDS if k not in ('clear', 'sigcont'))})"
        )
    if not target:
        raise argparse.ArgumentTypeError(f"fault {text!r} needs a target: KIND:TARGET")
    return kind, target


def _mbd(*args: str) -> list[str]:
    return [sys.executable, "-m", "mbd", *args]


class Demo:
    """One run: the stack process, the supervisor process, the faults.  Owns what it starts."""

    def __init__(
        self,
        model_path: str | os.PathLike[str] = DEFAULT_MODEL,
        endpoint: str | None = None,
        stable: float | None = None,
        console: Console | None = None,
        workdir: str | os.PathLike[str] | None = None,
    ) -> None:
        self.model_path = Path(model_path)
        self.model = load_model(self.model_path)
        self.endpoint = endpoint or f"tcp/127.0.0.1:{free_port()}"
        check_endpoint(self.endpoint, resolve_security(), "stack", listening=True)
        self.stable = stable
        self.console = console or Console(highlight=False)
        self._tmp = tempfile.TemporaryDirectory(prefix="mbd-demo-")
        self.dir = Path(workdir) if workdir is not None else Path(self._tmp.name)
        self.events_path = self.dir / "events.jsonl"
        self.history_path = self.dir / "history.json"
        self.start_wall = time.time()
        self.t0 = time.monotonic()
        self.stack: subprocess.Popen[str] | None = None
        self.supervisor: subprocess.Popen[bytes] | None = None
        self.session: Any = None
        self.faults: list[dict[str, Any]] = []
        self.outcomes: list[bool] = []
        self.healthy = False
        self.cost: dict[str, float] = {}
        self._live: queue.SimpleQueue[Event] = queue.SimpleQueue()
        self._seen: list[Event] = []
        self._subscriber: Any = None
        self._stop = threading.Event()
        self._stack_lines: queue.SimpleQueue[str | None] = queue.SimpleQueue()
        self._lines = EventLines()

    # -- time and output -------------------------------------------------------------
    def now(self) -> float:
        return round(time.monotonic() - self.t0, 3)

    def say(self, text: str, style: str = "") -> None:
        """One line, stamped; a long one is wrapped by rich under its text, not under the stamp."""
        stamp = f"{self.now():7.2f} "
        body = Text(text, style=style)
        for number, line in enumerate(body.wrap(self.console, max(20, self.console.width - len(stamp)))):
            line.rstrip()
            self.console.print(Text(stamp if number == 0 else " " * len(stamp), style="dim") + line)

    # -- life cycle ------------------------------------------------------------------
    def start(self, timeout: float = 150.0, attempts: int = 3) -> None:
        """Start the stack, wait until it is up, then start the supervisor and wait for it.

        A stack whose service exits while starting (a loaded machine) is started again,
        up to ``attempts`` times in all."""
        deadline = time.monotonic() + timeout
        for attempt in range(1, attempts + 1):
            try:
                self._start_stack(max(10.0, deadline - time.monotonic()))
                break
            except StackUnavailableError as error:
                self._stop_process("robot stack", self.stack)
                if attempt == attempts or time.monotonic() >= deadline:
                    raise
                self.say(f"{error.message}: starting the stack again", "red")
        self._start_supervisor(deadline)

    def _start_stack(self, timeout: float) -> None:
        self.say(f"starting the robot stack from {self.model_path.name} on {self.endpoint}")
        self._stack_lines = queue.SimpleQueue()
        # the demo owns the stack and the supervisor: they die with it, even when it is SIGKILLed
        self.stack = cast(
            "subprocess.Popen[str]",
            popen_dying_with_parent(
                _mbd(
                    "robot",
                    "--endpoint",
                    self.endpoint,
                    "--model",
                    str(self.model_path),
                    "--start-timeout",
                    f"{max(10.0, timeout - 5.0):g}",
                ),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                start_new_session=True,
            ),
        )
        threading.Thread(target=self._read_stack, args=(self.stack, self._stack_lines), daemon=True).start()
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._stack_lines.get(timeout=max(0.1, deadline - time.monotonic()))
            except queue.Empty:
                raise StackUnavailableError(f"the robot stack did not come up within {timeout:g} s") from None
            if line is None:
                raise StackUnavailableError("the robot stack exited while starting") from None
            if "stack up" in line:
                self.say(line.strip(), "green")
                return
            self.say(f"stack: {line.strip()}", "red")

    def _start_supervisor(self, deadline: float) -> None:
        self.session = open_client(self.endpoint, role="operator")  # it injects the faults
        self._subscriber = self.session.declare_subscriber(f"{SUPERVISOR_PREFIX}/events", self._on_sample)
        command = [
            "supervise",
            str(self.model_path),
            "--connect",
            self.endpoint,
            "--observers",
            "robot-stack",
            "--events",
            str(self.events_path),
            "--history",
            str(self.history_path),
            "--format",
            "json",
            "--stable",
            "auto" if self.stable is None else f"{self.stable:g}",
        ]
        self.say("starting the supervisor: mbd " + " ".join(command[:2]) + " ...")
        self.supervisor = popen_dying_with_parent(
            _mbd(*command),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        if not self.pump(
            min(30.0, max(1.0, deadline - time.monotonic())), lambda: bool(self._kinds(EventKind.STARTED))
        ):
            detail = ""
            if self.supervisor.poll() is not None and self.supervisor.stderr is not None:
                detail = ": " + self.supervisor.stderr.read().decode(errors="replace").strip()[-300:]
            raise StackUnavailableError("the supervisor did not start" + detail)
        self.say(f"supervisor up (pid {self.supervisor.pid}), a client of the stack's router", "green")

    @staticmethod
    def _read_stack(process: subprocess.Popen[str], lines: queue.SimpleQueue[str | None]) -> None:
        assert process.stdout is not None
        for line in process.stdout:
            lines.put(line)
        lines.put(None)

    def _stop_process(self, name: str, process: subprocess.Popen[Any] | None) -> None:
        if process is None or process.poll() is not None:
            return
        self.say(f"stopping the {name}")
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=40)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()

    def close(self) -> None:
        if self._subscriber is not None:
            try:
                self._subscriber.undeclare()
            except Exception:
                pass
            self._subscriber = None
        started = self.stack is not None
        for name, process in (("supervisor", self.supervisor), ("robot stack", self.stack)):
            self._stop_process(name, process)
        if self.session is not None:
            self.session.close()
            self.session = None
        self._tmp.cleanup()
        if started:
            self._say_stopped()

    def _leftovers(self) -> list[int]:
        """The pids of processes still running for this run's stack (their command line names its endpoint)."""
        mine = {os.getpid()}
        found = []
        for process in psutil.process_iter(["pid", "cmdline"]):
            try:
                if process.info["pid"] not in mine and self.endpoint in " ".join(process.info["cmdline"] or ()):
                    found.append(int(process.info["pid"]))
            except (psutil.Error, TypeError):
                continue
        return found

    def _say_stopped(self, wait: float = 10.0) -> None:
        """The last line: the stack and the supervisor are gone, every process of them."""
        end = time.monotonic() + wait
        left = self._leftovers()
        while left and time.monotonic() < end:
            time.sleep(0.2)
            left = self._leftovers()
        if left:
            self.say(
                f"the stack did not stop: {len(left)} of its processes still run (pids "
                f"{' '.join(map(str, sorted(left)))})",
                "bold red",
            )
        else:
            self.say("stack stopped: the supervisor and every service of the stack exited", "green")

    def __enter__(self) -> Demo:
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

    # -- the supervisor's events -------------------------------------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            self._live.put(event_from_json(sample.payload.to_bytes().decode()))
        except Exception:  # not an event: not ours to judge
            pass

    def _kinds(self, *kinds: EventKind) -> list[Event]:
        return [e for e in self._seen if e.KIND in kinds]

    def _show(self, event: Event) -> None:
        kind = event.KIND
        if kind is EventKind.OBSERVATION:
            return
        style = {
            EventKind.DETECTION: "yellow",
            EventKind.DIAGNOSIS: "bold red",
            EventKind.REPAIR: "cyan",
            EventKind.FINDING: "magenta",
            EventKind.RECOVERED: "bold green",
        }.get(kind, "")
        self.say(self._lines.line(event), style)

    def pump(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Show the supervisor's events for up to ``seconds``; True once ``until`` holds."""
        end = time.monotonic() + seconds
        while not self._stop.is_set():
            try:
                while True:
                    event = self._live.get_nowait()
                    self._seen.append(event)
                    self._show(event)
            except queue.Empty:
                pass
            if until is not None and until():
                return True
            if time.monotonic() >= end:
                return False
            if self.supervisor is not None and self.supervisor.poll() is not None:
                self.say(f"the supervisor exited with status {self.supervisor.returncode}", "red")
                return False
            time.sleep(0.1)
        return False

    # -- health ----------------------------------------------------------------------
    def health(self) -> dict[str, Any]:
        """The supervisor's verdict (:func:`mbd.health.assess`); unhealthy when it does not answer."""
        assert self.session is not None
        try:
            for reply in self.session.get(f"{SUPERVISOR_PREFIX}/health", timeout=5.0):
                if reply.ok is not None:
                    return dict(json.loads(reply.ok.payload.to_bytes()))
        except Exception as error:
            return {"healthy": False, "reason": str(error)}
        return {"healthy": False, "reason": "the supervisor does not answer"}

    def wait_healthy(self, seconds: float, hold: float | None = None) -> bool:
        """Wait until the stack is healthy and stays so for ``hold`` seconds (default:
        the slowest observer's settle time: what it saw before may still arrive)."""
        hold = self.settle_hold() if hold is None else hold
        since: list[float] = []

        def steady() -> bool:
            if not self.health().get("healthy"):
                since.clear()
                return False
            if not since:
                since.append(time.monotonic())
            return time.monotonic() - since[0] >= hold

        return self.pump(seconds, steady)

    def settle_hold(self) -> float:
        return 1.0 if self.stable is None else min(self.stable, 5.0)

    # -- faults ----------------------------------------------------------------------
    def inject(self, kind: str, target: str, on: bool = True) -> None:
        assert self.session is not None
        inject(kind, target, session=self.session, on=on)
        if on:
            self.faults.append({"kind": kind, "target": target, "at": time.time()})
            self.say(f"injected fault: {kind} {target}", "bold yellow")
        else:
            self.say(f"{kind} {target} switched off (as a person would)")

    def run_fault(self, kind: str, target: str, deadline: float) -> bool:
        """Inject one fault, wait until it is handled and the stack is healthy again."""
        self.inject(kind, target)
        since = self.faults[-1]["at"]

        def done() -> bool:
            return handled(self._seen, since)

        if not self.pump(max(0.0, deadline - time.monotonic()), done):
            self.outcomes.append(False)
            return False
        if kind in PERSON_CLEARS:
            self.inject(kind, target, on=False)
        else:  # a repair: wait for the supervisor to see the observations agree again
            self.pump(
                max(0.0, deadline - time.monotonic()),
                lambda: any(isinstance(e, Recovered) and e.at >= since for e in self._seen),
            )
        ok = self.wait_healthy(max(0.0, deadline - time.monotonic()))
        self.outcomes.append(ok)
        return ok

    def measure_supervisor(self) -> None:
        """The supervisor process's CPU share since it started and its resident memory."""
        if self.supervisor is None or self.supervisor.poll() is not None:
            return
        try:
            process = psutil.Process(self.supervisor.pid)
            times = process.cpu_times()
            wall = max(1e-9, time.time() - process.create_time())
            self.cost = {
                "cpu_percent": round(100.0 * (times.user + times.system) / wall, 2),
                "rss_mb": round(process.memory_info().rss / 2**20, 1),
            }
        except psutil.Error:
            pass

    def finish(self, settle: float = 0.0) -> bool:
        """The end-of-run verdict: every fault handled, and the stack healthy, steadily, within
        ``settle`` seconds (a picture still settling after the last fault is waited for)."""
        self.measure_supervisor()
        # the verdict is the steady picture (healthy for a settle time in a row), not one
        # instant after it: a passing detection on a loaded machine (the drive command seen
        # before the wheels turn) is not a fault unless it lasts to a diagnosis
        steady = self.wait_healthy(settle) if settle > 0 else bool(self.health().get("healthy"))
        verdict: dict[str, Any] = {"healthy": True} if steady else self.health()
        self.healthy = steady and all(self.outcomes) and len(self.outcomes) == len(self.faults)
        state = "healthy" if self.healthy else "NOT healthy"
        why = ""
        if not self.healthy:
            reasons = [k for k in ("unknown", "false", "components") if verdict.get(k)]
            why = " (" + "; ".join(f"{k}: {', '.join(verdict[k])}" for k in reasons) + ")" if reasons else ""
        self.say(
            f"end of run: {state}{why}; supervisor {self.cost.get('cpu_percent', '?')} % CPU, "
            f"{self.cost.get('rss_mb', '?')} MB",
            "bold green" if self.healthy else "bold red",
        )
        return self.healthy

    def events(self) -> list[Event]:
        """The supervisor's event log file."""
        if not self.events_path.exists():
            return []
        return read_events(self.events_path)

    def report(self) -> dict[str, Any]:
        return build_report(self.events(), self.start_wall, self.faults, healthy=self.healthy, supervisor=self.cost)

    def timeline(self) -> Any:
        """The run's timing diagram data, read from the event log."""
        from mbd.robot.timeline import Timeline

        events = self.events()
        start = self.start_wall
        data = self.report()
        changes = [(round(e.at - start, 3), e.atom, e.value) for e in events if isinstance(e, Observation)]
        end = max([e.at - start for e in events], default=self.now())
        return Timeline(
            changes=changes,
            faults=data.get("faults") or ([data["fault"]] if data["fault"] else []),
            diagnoses=data["diagnoses"],
            repairs=data["repairs"],
            findings=data.get("findings", []),
            end=end,
            software=software_observations(compile_model(self.model)),
        )


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="run the simulated robot, the supervisor daemon and a scripted run of faults",
        description="Start the robot stack and a separate supervisor, inject faults and watch them repaired.",
    )
    parser.add_argument(
        "--fault",
        type=parse_fault,
        default=None,
        metavar="KIND:TARGET",
        help="inject this one fault once the stack is healthy, wait for recovery, end",
    )
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds at most")
    parser.add_argument("--report", default=None, metavar="FILE", help="write the run's report as JSON")
    parser.add_argument(
        "--timeline",
        default=None,
        metavar="FILE",
        help="draw the timing diagram of the run (.png, .svg or .pdf; needs matplotlib)",
    )
    parser.add_argument("--events", default=None, metavar="FILE", help="keep the supervisor's event log here")
    parser.add_argument("--model", default=str(DEFAULT_MODEL), help=argparse.SUPPRESS)
    parser.add_argument("--endpoint", default=None, help="Zenoh endpoint of the stack (default: a free port)")
    add_security_options(parser)
    parser.add_argument(
        "--stable",
        default="auto",
        metavar="S|auto",
        help="the supervisor's stable window: seconds, or auto (default; the seed used 5)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from mbd.cli.supervise import parse_stable

    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration must be positive, not {args.duration:g}")
    try:
        stable = parse_stable(args.stable)
    except argparse.ArgumentTypeError as error:
        raise UsageError(str(error)) from None
    for option, value in (("report", args.report), ("timeline", args.timeline), ("events", args.events)):
        if value is not None and not Path(value).resolve().parent.is_dir():
            raise UsageError(f"cannot write the {option}: folder {Path(value).resolve().parent} does not exist")
    if args.timeline is not None and Path(args.timeline).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise UsageError(f"--timeline {args.timeline!r}: the file name must end in .png, .svg or .pdf")
    script = [args.fault] if args.fault else list(DEFAULT_SCRIPT)
    # a loaded machine: a stack start of a minute, restarts of half a minute per service
    duration = args.duration if args.duration is not None else 150.0 + 90.0 * len(script)
    deadline = time.monotonic() + duration
    use_security_file(args.security, args.allow_plain_remote)
    demo = Demo(args.model, endpoint=args.endpoint, stable=stable)
    known = set(demo.model.components)
    for kind, target in script:
        if kind not in HARDWARE_FAULTS and target not in known:
            raise UsageError(f"fault target {target!r} is not a component of the model")
    previous = {sig: signal.signal(sig, lambda *_: demo.request_stop()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with demo:
            if not demo.wait_healthy(max(1.0, min(60.0, deadline - time.monotonic()))):
                demo.say("the stack did not become healthy in time: " + json.dumps(demo.health()), "red")
            else:
                demo.say("stack healthy: every observation correct, every component running", "green")
                for kind, target in script:
                    if time.monotonic() >= deadline or demo._stop.is_set():
                        break
                    if not demo.run_fault(kind, target, deadline):
                        demo.say(f"no recovery from {kind} {target} within the run", "red")
                        break
            ok = demo.finish(settle=max(5.0, min(30.0, deadline - time.monotonic())))
            demo.pump(0.5)
            if args.events is not None and demo.events_path.exists():
                atomic_write_text(Path(args.events), demo.events_path.read_text(encoding="utf-8"))
            if args.report is not None:
                atomic_write_text(Path(args.report), json.dumps(demo.report(), indent=2) + "\n")
            if args.timeline is not None:
                from mbd.robot.timeline import draw_timeline

                draw_timeline(demo.timeline(), args.timeline, "mbd demo: " + ", ".join(f"{k} {t}" for k, t in script))
                demo.say(f"timing diagram written to {args.timeline}")
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0 if ok else 1
