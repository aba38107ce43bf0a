"""Components as local child processes: the local implementation of :class:`ProcessControl`.

Each component runs from its :class:`~mbd.repair.launch.LaunchSpec` as a child
process that leads its own process group (``start_new_session=True``), so that
the whole group, with everything it forked, is signalled at once.  Stopping
follows systemd's ``KillMode=control-group`` and ``TimeoutStopSec``: SIGTERM to
the group, SIGCONT right after (a SIGSTOPped process cannot act on a SIGTERM
until it runs again), wait the stop timeout, then SIGKILL.  Descendants that
left the group (``setsid``) are found through psutil's process tree, and
remembered whenever the controller looks, so that they are signalled too even
after their parent died.  The child itself is always reaped (no zombies of
ours are left); grandchildren are reaped by their own parents or by init.

``status`` counts the live (not zombie) processes of the component: the
members of its group plus remembered descendants.

The processes die with the controller (a launcher that is SIGKILLed must not
leave its stack running, nor let the next launcher run every component twice):

- each child asks the kernel for ``PR_SET_PDEATHSIG`` (``prctl(2)``, SIGKILL)
  before it runs the component's program.  The kernel sends it when the
  *thread* that forked the child ends, so every child is forked by one
  long-lived spawner thread, never by a short-lived caller's thread;
- with a ``state_dir``, a pid file per component (``COMPONENT.pid``: its process
  group and the start time of its leader) is written at start and removed at
  stop; a new controller on the same folder ends the groups a dead one left
  (what forked out of the child's reach, e.g. a grandchild, goes with its group).
"""

from __future__ import annotations

import ctypes
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import psutil

from mbd.errors import UsageError
from mbd.repair.launch import LaunchSpec
from mbd.repair.process_control import ComponentStatus, ProcessState

__all__ = ["LocalProcessControl", "popen_dying_with_parent", "stop_process_group"]

_POLL = 0.02
_PR_SET_PDEATHSIG = 1


def _load_prctl() -> ctypes._NamedFuncPointer | None:
    if not sys.platform.startswith("linux"):
        return None  # pragma: no cover
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # pragma: no cover
        return None


_PRCTL = _load_prctl()


def _die_with_parent(parent: int) -> None:
    """In the child, before exec: SIGKILL when the forking thread ends (and if it already has)."""
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the parent died between fork and prctl
        os._exit(1)


class _Spawner:
    """One long-lived thread that forks every child, so PR_SET_PDEATHSIG fires only when the
    process ends (it fires when the forking thread ends).

    The one thread of mbd that is never joined, by design: it must live as long as the
    process, or every child started through it would be killed with it."""

    def __init__(self) -> None:
        self._jobs: queue.SimpleQueue[tuple[Callable[[], subprocess.Popen[bytes]], list[object], threading.Event]]
        self._jobs = queue.SimpleQueue()
        self.thread = threading.Thread(target=self._run, name="mbd-spawner", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while True:
            make, box, done = self._jobs.get()
            try:
                box.append(make())
            except BaseException as error:
                box.append(error)
            done.set()

    def spawn(self, make: Callable[[], subprocess.Popen[bytes]]) -> subprocess.Popen[bytes]:
        box: list[object] = []
        done = threading.Event()
        self._jobs.put((make, box, done))
        done.wait()
        if isinstance(box[0], BaseException):
            raise box[0]
        return box[0]  # type: ignore[return-value]


def popen_dying_with_parent(argv: Sequence[str], **options: object) -> subprocess.Popen[bytes]:
    """``subprocess.Popen(argv, **options)`` for a child that is SIGKILLed when this process ends."""
    parent = os.getpid()

    def make() -> subprocess.Popen[bytes]:
        return subprocess.Popen(list(argv), preexec_fn=lambda: _die_with_parent(parent), **options)  # type: ignore[call-overload, no-any-return]

    return _spawner().spawn(make)


def stop_process_group(process: subprocess.Popen[Any], timeout: float) -> None:
    """End the process group that ``process`` leads (started with ``start_new_session``) and reap it.

    SIGTERM to the group, then SIGKILL to what is left after ``timeout`` seconds, as
    :meth:`LocalProcessControl.stop` does for a component; a group already gone is no error.
    """
    try:
        os.killpg(process.pid, signal.SIGTERM)
        process.wait(timeout=timeout)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait()


_SPAWNER: _Spawner | None = None
_SPAWNER_LOCK = threading.Lock()


def _spawner() -> _Spawner:
    global _SPAWNER
    with _SPAWNER_LOCK:
        if _SPAWNER is None:
            _SPAWNER = _Spawner()
        return _SPAWNER


#: One pass over the process table: each pid's children, and each pid's process group.
_Table = tuple[dict[int, list[int]], dict[int, int]]


class _StatCache:
    """Each process's parent and process group, read from ``/proc/PID/stat`` once the
    process is older than :attr:`young` seconds in our eyes, and reused while its pid is listed.

    A scan lists ``/proc`` (cheap) and reads the stat file only of pids it has not
    seen for :attr:`young` seconds: a child between ``fork`` and ``setsid``/``exec`` still
    changes them; after that a parent changes only when the parent dies (its
    children are remembered by then: :meth:`LocalProcessControl._members`).  Reading
    every stat file each time cost about 20 ms a scan with two hundred processes on a
    loaded machine, and the launcher scans twice a second while its counts are published.
    """

    young = 2.0

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._known: dict[int, tuple[float, int, int]] = {}  # pid -> (first seen, parent, group)
        # the last listing of /proc, until when it had young entries, and its table
        self._last: tuple[list[str], float, _Table] | None = None

    def table(self) -> _Table:
        names = os.listdir("/proc")
        now = time.monotonic()
        children: dict[int, list[int]] = {}
        groups: dict[int, int] = {}
        with self._lock:
            last = self._last
            if last is not None and last[0] == names and now >= last[1]:
                return last[2]  # the same processes, none young: the same table (never changed by callers)
            known = self._known
            listed: set[int] = set()
            for name in names:
                if not name.isdigit():
                    continue
                pid = int(name)
                listed.add(pid)
                entry = known.get(pid)
                if entry is None or now - entry[0] < self.young:
                    try:
                        with open(f"/proc/{name}/stat", "rb") as handle:
                            data = handle.read()
                    except OSError:  # gone meanwhile
                        known.pop(pid, None)
                        continue
                    fields = data[data.rfind(b")") + 2 :].split()
                    if len(fields) < 3:
                        continue
                    entry = (entry[0] if entry is not None else now, int(fields[1]), int(fields[2]))
                    known[pid] = entry
                children.setdefault(entry[1], []).append(pid)
                groups[pid] = entry[2]
            if len(known) > len(listed):
                for pid in [p for p in known if p not in listed]:
                    del known[pid]
            youngest = max((entry[0] for entry in known.values()), default=now - self.young)
            self._last = (names, youngest + self.young, (children, groups))
        return children, groups


_STAT_CACHE = _StatCache()


def _process_table() -> _Table:
    """Every process's parent and process group, in one pass over ``/proc``
    (``/proc/PID/stat``: fields 4 and 5, after the parenthesised command name; see :class:`_StatCache`)."""
    try:
        return _STAT_CACHE.table()
    except OSError:  # pragma: no cover - no /proc: ask psutil, one process at a time
        return _process_table_psutil()


def _process_table_psutil() -> _Table:  # pragma: no cover - platforms without /proc
    children: dict[int, list[int]] = {}
    groups: dict[int, int] = {}
    for proc in psutil.process_iter(["ppid"]):
        ppid = proc.info.get("ppid")
        if ppid is not None:
            children.setdefault(int(ppid), []).append(proc.pid)
        try:
            groups[proc.pid] = os.getpgid(proc.pid)
        except (ProcessLookupError, PermissionError):
            continue
    return children, groups


def _alive(proc: psutil.Process) -> bool:
    try:
        return bool(proc.is_running()) and bool(proc.status() != psutil.STATUS_ZOMBIE)
    except (psutil.NoSuchProcess, psutil.AccessDenied):
        return False


def _stat_fields(pid: int) -> list[bytes] | None:
    """The fields of ``/proc/PID/stat`` after the command name (state first); None when gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            data = handle.read()
    except OSError:
        return None
    fields = data[data.rfind(b")") + 2 :].split()
    return fields if len(fields) > 19 else None


def _start_of(pid: int) -> bytes | None:
    """The process's start time (clock ticks after boot, as ``/proc`` says it); None when gone."""
    fields = _stat_fields(pid)
    return fields[19] if fields is not None else None


def _still_alive(pid: int, start: bytes, states: dict[int, bytes] | None = None) -> bool:
    """The process that started at ``start`` still runs and is no zombie: one read of its stat
    file (its state letter is kept in ``states``)."""
    fields = _stat_fields(pid)
    if fields is None or fields[19] != start:
        return False
    if states is not None:
        states[pid] = fields[0]
    return fields[0] not in (b"Z", b"X")


def _signal(proc: psutil.Process, sig: int) -> None:
    try:
        proc.send_signal(sig)
    except (psutil.NoSuchProcess, psutil.AccessDenied, ProcessLookupError):
        pass


@dataclass
class _Run:
    """One start of a component: its child process and what it forked."""

    popen: subprocess.Popen[bytes]
    pgid: int
    started_at: float
    ready: bool = False
    stopped: bool = False
    failed: str = ""
    detail: str = ""
    known: dict[int, psutil.Process] = field(default_factory=dict)
    #: pid -> the start time field of its ``/proc/PID/stat`` when first seen (a reused pid differs)
    starts: dict[int, bytes] = field(default_factory=dict)
    #: pid -> its state letter at the last look (``T``: stopped)
    states: dict[int, bytes] = field(default_factory=dict)


class LocalProcessControl:
    """Run, watch and stop components as local child processes (:class:`ProcessControl`).

    ``clock`` is the monotonic clock that times readiness and stop timeouts
    and stamps ``started_at`` (it must advance with real time).  ``log_dir``,
    if given, receives ``COMPONENT.log`` with each component's stdout and
    stderr; otherwise their output is discarded.  Use it as a context manager,
    or call :meth:`close`, to stop everything it started.  ``die_with_parent``
    (default) makes every child die with this process; ``state_dir`` keeps a pid
    file per component there and ends what a dead controller left behind.
    """

    def __init__(
        self,
        specs: Sequence[LaunchSpec],
        clock: Callable[[], float] = time.monotonic,
        log_dir: str | os.PathLike[str] | None = None,
        *,
        die_with_parent: bool = True,
        state_dir: str | os.PathLike[str] | None = None,
    ) -> None:
        self._specs: dict[str, LaunchSpec] = {}
        for spec in specs:
            if spec.component in self._specs:
                raise UsageError(f"two launch descriptions for component {spec.component}")
            self._specs[spec.component] = spec
        self._clock = clock
        self._log_dir = Path(log_dir) if log_dir is not None else None
        self._runs: dict[str, _Run] = {}
        self._locks = {name: threading.RLock() for name in self._specs}
        self._die_with_parent = die_with_parent
        self._state_dir = Path(state_dir) if state_dir is not None else None
        self.ended_leftovers: list[int] = []  # pids a dead controller left, ended at construction
        if self._state_dir is not None:
            self._state_dir.mkdir(parents=True, exist_ok=True)
            self._end_leftovers()

    # -- ProcessControl ------------------------------------------------------

    def components(self) -> Sequence[str]:
        return tuple(self._specs)

    def spec(self, component: str) -> LaunchSpec:
        """The launch description of a component."""
        try:
            return self._specs[component]
        except KeyError:
            raise UsageError(f"no launch description for component {component!r}") from None

    def status(self, component: str) -> ComponentStatus:
        return self._status(component, None)

    def _status(self, component: str, table: _Table | None) -> ComponentStatus:
        spec = self.spec(component)
        with self._locks[component]:
            run = self._runs.get(component)
            if run is None:
                return ComponentStatus(component, ProcessState.STOPPED, (), spec.processes, detail="not started")
            members = self._members(run, table)
            pids = tuple(sorted(p.pid for p in members))
            code = run.popen.poll()
            if run.failed and (run.stopped or code is not None or len(members) < spec.processes):
                state, detail = ProcessState.FAILED, run.failed
            elif run.stopped:
                state, detail = ProcessState.STOPPED, run.detail
            elif code is not None:
                state, detail = ProcessState.EXITED, f"exited with status {code}"
            else:  # the state follows the processes: a component marked failed whose processes run, runs
                if not run.ready and len(members) >= spec.processes and spec.ready.kind in ("alive", "probe"):
                    run.ready = self._rule_holds(spec, run, self._clock())  # started without wait_ready
                state = ProcessState.RUNNING if run.ready else ProcessState.STARTING
                detail = "suspended (SIGSTOP)" if self._suspended(members, run) else ""
                if run.failed:
                    detail = "; ".join(d for d in (detail, f"marked failed ({run.failed}) but its processes run") if d)
            return ComponentStatus(component, state, pids, spec.processes, code, detail, run.started_at)

    def statuses(self) -> Sequence[ComponentStatus]:
        table = _process_table()
        return [self._status(name, table) for name in self._specs]

    def marks(self) -> tuple[tuple[str, int, bool, bool, str], ...]:
        """What this control did to its components, in a form that compares equal until it
        starts, stops, readies or fails one (:class:`mbd.repair.count_watch.CountWatch`)."""
        return tuple((name, id(run), run.ready, run.stopped, run.failed) for name, run in list(self._runs.items()))

    def counted_starts(self) -> dict[int, bytes]:
        """Every process the last status counted: pid -> the start field of its ``/proc/PID/stat``
        (``b""`` where none was read: it cannot be told apart from a later process of its pid;
        a caller that asks for a pid the last status did not count gets none either)."""
        starts: dict[int, bytes] = {}
        for name in self._specs:
            with self._locks[name]:
                run = self._runs.get(name)
                if run is not None:
                    starts.update((pid, run.starts.get(pid, b"")) for pid in run.known)
        return starts

    @staticmethod
    def start_of(pid: int) -> bytes | None:
        """The start field of ``/proc/PID/stat`` (None: gone); as :meth:`counted_starts` gives it."""
        return _start_of(pid)

    def ready_timeout(self, component: str) -> float:
        return float(self.spec(component).ready_timeout)

    def start(self, component: str) -> ComponentStatus:
        spec = self.spec(component)
        with self._locks[component]:
            run = self._runs.get(component)
            if run is not None and not run.stopped and run.popen.poll() is None:
                return self.status(component)
            if run is not None and not run.stopped:
                self.stop(component)  # it exited; do not leave what it forked behind
            stdout: int | object = subprocess.DEVNULL
            handle = None
            if self._log_dir is not None:
                self._log_dir.mkdir(parents=True, exist_ok=True)
                handle = open(self._log_dir / f"{component}.log", "ab")
                stdout = handle
            try:
                parent = os.getpid()

                def make() -> subprocess.Popen[bytes]:
                    return subprocess.Popen(
                        list(spec.argv),
                        cwd=spec.cwd,
                        env=spec.environment(),
                        stdin=subprocess.DEVNULL,
                        stdout=stdout,  # type: ignore[arg-type]
                        stderr=subprocess.STDOUT if handle is not None else subprocess.DEVNULL,
                        start_new_session=True,
                        close_fds=True,
                        preexec_fn=(lambda: _die_with_parent(parent)) if self._die_with_parent else None,
                    )

                popen = _spawner().spawn(make) if self._die_with_parent else make()
            except OSError as error:
                self._runs.pop(component, None)
                where = f" ({spec.location.source}:{spec.location.line})" if spec.location else ""
                return ComponentStatus(
                    component,
                    ProcessState.FAILED,
                    (),
                    spec.processes,
                    None,
                    f"cannot start {spec.argv[0]}: {error}{where}",
                )
            finally:
                if handle is not None:
                    handle.close()
            self._runs[component] = _Run(popen, popen.pid, self._clock())
            self._write_pid_file(component, popen.pid)
            return self.status(component)

    def wait_ready(self, component: str, timeout: float) -> bool:
        spec = self.spec(component)
        deadline = self._clock() + timeout
        while True:
            with self._locks[component]:
                run = self._runs.get(component)
                if run is None or run.stopped or run.failed:
                    return False
                if run.popen.poll() is not None:
                    return False
                members = self._members(run)
                if len(members) >= spec.processes and self._rule_holds(spec, run, deadline):
                    run.ready = True
                    return True
            now = self._clock()
            if now >= deadline:
                return False
            time.sleep(max(0.0, min(spec.ready.interval, _POLL * 5, deadline - now)))

    def stop(self, component: str, timeout: float | None = None) -> ComponentStatus:
        return self.stop_many([component], [timeout])[0]

    def stop_many(
        self, components: Sequence[str], timeouts: Sequence[float | None] | None = None
    ) -> list[ComponentStatus]:
        """Stop several components together: SIGTERM (and SIGCONT) to all of them first, then
        wait for each within its own stop timeout, SIGKILL what is left; the statuses in order.

        The components of one stop wave depend on none of each other, so a wave costs
        its slowest stop, not the sum (``stop`` is one component's batch)."""
        specs = [self.spec(component) for component in components]
        given = list(timeouts) if timeouts is not None else [None] * len(components)
        if len(given) != len(components):
            raise UsageError("stop_many: one timeout (or None) per component")
        limits = [spec.stop_timeout if t is None else t for spec, t in zip(specs, given)]
        locks = [self._locks[name] for name in sorted(set(components))]  # one order: no deadlock
        for lock in locks:
            lock.acquire()
        try:
            begun: list[tuple[str, _Run, list[psutil.Process], float, float]] = []
            for component, limit in zip(components, limits):
                run = self._runs.get(component)
                if run is None or any(name == component for name, *_ in begun):
                    continue
                if run.stopped and not self._members(run):
                    continue
                targets = self._members(run)
                if not targets and run.popen.poll() is not None:
                    run.stopped, run.detail = True, f"had exited with status {run.popen.returncode}"
                    continue
                self._signal_all(run, targets, signal.SIGTERM)
                self._signal_all(run, targets, signal.SIGCONT)
                begun.append((component, run, targets, self._clock() + limit, limit))
            for component, run, targets, deadline, limit in begun:
                left = self._wait_gone(run, targets, deadline)
                if left:
                    self._signal_all(run, left, signal.SIGKILL)
                    left = self._wait_gone(run, left, self._clock() + 5.0)
                    detail = f"killed after {limit:g} s"
                else:
                    detail = "terminated"
                try:
                    run.popen.wait(timeout=5.0)
                except subprocess.TimeoutExpired:  # pragma: no cover - SIGKILL cannot be ignored
                    detail += "; main process did not die"
                if left:  # pragma: no cover
                    detail += f"; {len(left)} process(es) would not die"
                run.stopped, run.ready, run.detail = True, False, detail
                self._remove_pid_file(component)
            return [self._stopped_status(component) for component in components]
        finally:
            for lock in reversed(locks):
                lock.release()

    def _stopped_status(self, component: str) -> ComponentStatus:
        spec = self.spec(component)
        if component not in self._runs:
            return ComponentStatus(component, ProcessState.STOPPED, (), spec.processes, detail="not started")
        return self.status(component)

    # -- beyond the interface ------------------------------------------------

    def mark_failed(self, component: str, detail: str) -> None:
        """Record that the component was given up on (state ``failed`` until started again)."""
        with self._locks[component]:
            run = self._runs.get(component)
            if run is not None:
                run.failed = detail or "failed"

    def close(self, timeout: float | None = None) -> None:
        """Stop every component this controller started, last started first.

        ``timeout`` overrides every component's stop timeout (None: their own).
        """
        for name in sorted(self._runs, key=lambda n: self._runs[n].started_at, reverse=True):
            self.stop(name, timeout)

    def __enter__(self) -> LocalProcessControl:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- pid files -----------------------------------------------------------

    def _pid_file(self, component: str) -> Path | None:
        return None if self._state_dir is None else self._state_dir / f"{component}.pid"

    def _write_pid_file(self, component: str, pid: int) -> None:
        path = self._pid_file(component)
        if path is None:
            return
        try:
            created = psutil.Process(pid).create_time()
        except psutil.NoSuchProcess:
            return
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps({"pgid": pid, "created": created}))
        os.replace(tmp, path)

    def _remove_pid_file(self, component: str) -> None:
        path = self._pid_file(component)
        if path is not None:
            try:
                path.unlink()
            except FileNotFoundError:
                pass

    def _end_leftovers(self) -> None:
        """SIGKILL the process groups the pid files of a dead controller name (started no earlier
        than the group leader they recorded, so a reused pid is not mistaken for them)."""
        assert self._state_dir is not None
        for path in self._state_dir.glob("*.pid"):
            try:
                data = json.loads(path.read_text())
                pgid, created = int(data["pgid"]), float(data["created"])
            except (OSError, ValueError, KeyError, TypeError):
                path.unlink(missing_ok=True)
                continue
            members = []
            for proc in psutil.process_iter(["pid", "create_time"]):
                try:
                    if os.getpgid(proc.pid) == pgid and proc.info["create_time"] >= created - 0.01:
                        members.append(proc)
                except (ProcessLookupError, PermissionError, psutil.NoSuchProcess):
                    continue
            for proc in members:
                _signal(proc, signal.SIGKILL)
                self.ended_leftovers.append(proc.pid)
            psutil.wait_procs(members, timeout=5.0)
            path.unlink(missing_ok=True)

    # -- helpers -------------------------------------------------------------

    def _members(self, run: _Run, table: _Table | None = None) -> list[psutil.Process]:
        """Live processes of the run: the child, its group, remembered ones, and their descendants.

        ``table`` is one pass over the process table (:func:`_process_table`); without it
        one is made.  One pass serves every component of :meth:`statuses`: a status no
        longer reads the whole process table twice per component.  A process already
        remembered is checked with one read of its ``/proc/PID/stat`` (:func:`_still_alive`),
        not re-read through psutil."""
        children, groups = table if table is not None else _process_table()
        known, starts = run.known, run.starts
        states: dict[int, bytes] = {}
        run.states = states
        found: dict[int, psutil.Process] = {}
        alive: dict[int, bool] = {}

        def live(proc: psutil.Process) -> bool:
            verdict = alive.get(proc.pid)
            if verdict is None:
                start = starts.get(proc.pid)
                if start is not None:
                    verdict = _still_alive(proc.pid, start, states)
                else:
                    states.pop(proc.pid, None)
                    verdict = _alive(proc)
                alive[proc.pid] = verdict
            return verdict

        def take(pid: int) -> None:
            proc = known.get(pid)
            if proc is not None and live(proc):
                found[pid] = proc
                return
            alive.pop(pid, None)
            start = _start_of(pid)  # before psutil's own read: a reused pid then fails the check
            try:
                proc = psutil.Process(pid)
            except psutil.NoSuchProcess:
                return
            if start is not None:
                starts[pid] = start
            found[pid] = proc

        if run.popen.poll() is None:
            take(run.popen.pid)
        for pid, group in groups.items():
            if group == run.pgid and pid not in found:
                take(pid)
        for pid, proc in list(known.items()):
            if pid not in found:
                found[pid] = proc  # psutil checks the creation time, so a reused pid is not ours
        todo = [p.pid for p in found.values() if live(p)]
        while todo:  # the descendants of the live ones
            for child in children.get(todo.pop(), ()):
                if child in found:
                    continue
                take(child)
                if child in found:
                    todo.append(child)
        members = [p for p in found.values() if live(p)]
        run.known = {p.pid: p for p in members}
        run.starts = {pid: start for pid, start in starts.items() if pid in run.known}
        return members

    @staticmethod
    def _suspended(members: Iterable[psutil.Process], run: _Run | None = None) -> bool:
        states = run.states if run is not None else {}
        for proc in members:
            state = states.get(proc.pid)
            if state is not None:  # read by _members just now
                if state in (b"T", b"t"):
                    return True
                continue
            try:
                if proc.status() == psutil.STATUS_STOPPED:
                    return True
            except psutil.NoSuchProcess:
                continue
        return False

    def _rule_holds(self, spec: LaunchSpec, run: _Run, deadline: float) -> bool:
        ready = spec.ready
        if ready.kind == "alive":
            return self._clock() - run.started_at >= ready.seconds
        if ready.kind == "probe":
            assert ready.probe is not None
            try:
                return bool(ready.probe())
            except Exception:  # a probe that raises says "not yet"
                return False
        remaining = max(0.05, deadline - self._clock())
        try:
            done = subprocess.run(
                list(ready.command),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                timeout=min(remaining, 5.0),
                cwd=spec.cwd,
                env=spec.environment(),
            )
        except (OSError, subprocess.TimeoutExpired):
            return False
        return done.returncode == 0

    def _signal_all(self, run: _Run, targets: Iterable[psutil.Process], sig: int) -> None:
        group_alive = any(self._in_group(p, run.pgid) for p in targets) or run.popen.poll() is None
        if group_alive:
            try:
                os.killpg(run.pgid, sig)
            except (ProcessLookupError, PermissionError):
                pass
        for proc in targets:
            if not self._in_group(proc, run.pgid):
                _signal(proc, sig)

    @staticmethod
    def _in_group(proc: psutil.Process, pgid: int) -> bool:
        try:
            return os.getpgid(proc.pid) == pgid
        except (ProcessLookupError, PermissionError):
            return False

    def _wait_gone(self, run: _Run, targets: list[psutil.Process], deadline: float) -> list[psutil.Process]:
        """Wait until every target is dead (reaping the child); the ones still alive at the deadline."""
        left = list(targets)
        pause = 0.001
        while True:
            if run.popen.poll() is None:
                try:  # block on the child itself: it usually goes first and fastest
                    run.popen.wait(timeout=max(0.0, min(pause, deadline - self._clock())))
                except subprocess.TimeoutExpired:
                    pass
            # processes forked while shutting down belong to the group too
            for proc in self._members(run):
                if all(proc.pid != p.pid for p in left):
                    left.append(proc)
            left = [p for p in left if _alive(p)]
            if not left or self._clock() >= deadline:
                return left
            if run.popen.poll() is not None:
                time.sleep(max(0.0, min(pause, deadline - self._clock())))
            pause = min(pause * 2, _POLL)
