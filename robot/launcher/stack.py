"""The whole stack on this machine: the Zenoh hub, the simulator and every service.

:class:`Stack` reads the model's ``<launch>`` elements (``sam_models/msl.xml`` by
default) into :class:`~mbd.repair.launch.LaunchSpec` objects, gives each the
stack's endpoint and CAN port and a readiness rule (its liveliness token
``robot/alive/<component>`` is present), and runs them with
:class:`~mbd.repair.local_process.LocalProcessControl`, starting each component
after everything it depends on (strong or weak; seed Section 6.5) in the
lexicographically smallest such order; components with nothing between them
start together (:func:`mbd.models.dependencies.start_waves`).  The simulator is hardware, not a SAM
component: the stack starts it first and stops it last.  The process control is
served over Zenoh (:mod:`mbd.repair.zenoh_server`) for supervisors elsewhere, and
every component's process count is published on :data:`~mbd.robot.keys.PROCESSES_KEY`
for process observers on other hosts.  Each start is one life of the stack with an
identity of its own (:attr:`Stack.identity`, :mod:`mbd.repair.stack`): its stack id is
in the environment of every process it starts and it is answered on
``robot/launcher/identity``, so process observers count this stack's processes only
and repair budgets belong to this life.

The hub (:mod:`mbd.robot.launcher.router`) listens on the stack's endpoint; when that
is not on loopback it also listens on a loopback endpoint of its own
(:attr:`Stack.local_endpoint`) that the stack's processes use.  Every process
of the stack reads the same security (``$MBD_SECURITY``: the file given, or the
credentials made on first start).  The launcher presents the ``stack`` identity; each
service and the simulator its own (``service-<component>``, :data:`mbd.robot.keys.SERVICES`),
whose password the launcher derives from the stack's and hands it in its environment,
so that the hub lets it put only on its own keys and serve only its own queryables.  With
``simulation`` (the default: the simulator is the hardware) the services offer
their fault-injection queryables; without it they do not.

With ``namespace`` every process of the stack finds it in ``$MBD_NAMESPACE`` and
every key of the stack is under ``NAME/`` on the wire (:mod:`mbd.namespace`);
the hub's access rules are those of that robot, and ``link`` connects the hub to
other routers (a base station's, other robots'): docs/fleet.md.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Sequence

import zenoh

from mbd.errors import RepairError, StackUnavailableError, UsageError
from mbd.models.dependencies import check_acyclic, start_order, start_waves
from mbd.models.reader import load_model
from mbd.namespace import NAMESPACE_ENV, check_namespace
from mbd.observers.session import free_endpoint, free_port
from mbd.repair.count_watch import CountWatch
from mbd.repair.launch import LaunchSpec, Readiness, parse_launch_specs
from mbd.repair.local_process import LocalProcessControl, popen_dying_with_parent, stop_process_group
from mbd.repair.stack import StackIdentity, new_identity
from mbd.repair.zenoh_server import ProcessControlServer
from mbd.robot.keys import ACCESS, CAN_PORT_ENV, ENDPOINT_ENV, PROCESSES_KEY, SIMULATION_ENV
from mbd.robot.launcher.router import RouterProcess
from mbd.robot.transport import open_client, stack_endpoint
from mbd.sam_models import model_path
from mbd.security import SECURITY_ENV, check_endpoint, is_loopback, parse_endpoint, resolve_security
from mbd.security.settings import IDENTITY_ENV, PASSWORD_ENV

__all__ = ["DEFAULT_MODEL", "Stack", "start_stack"]

#: The live robot stack's model, shipped as package data.
DEFAULT_MODEL = model_path("msl.xml")
#: A dead hub is started again at most this many times within :data:`HUB_RESTART_WINDOW`
#: seconds (as systemd's start limit); one more death stops the stack.
HUB_RESTARTS = 3
HUB_RESTART_WINDOW = 60.0
#: Seconds between two looks at the hub process.
HUB_WATCH_PERIOD = 0.2
log = logging.getLogger("mbd.robot.launcher.stack")


class _Tokens:
    """The liveliness tokens present on the hub, kept by a subscriber (history included)."""

    def __init__(self, session: zenoh.Session) -> None:
        self._alive: set[str] = set()
        self._lock = threading.Lock()
        self._subscriber = session.liveliness().declare_subscriber("robot/alive/**", self._on, history=True)

    def _on(self, sample: zenoh.Sample) -> None:
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(str(sample.key_expr))
            else:
                self._alive.discard(str(sample.key_expr))

    def present(self, key: str) -> bool:
        with self._lock:
            return key in self._alive


def _matched(publisher: object) -> bool:
    """Someone subscribes to what ``publisher`` sends (True when the session cannot say)."""
    status = getattr(publisher, "matching_status", None)
    try:
        return bool(status.matching) if status is not None else True
    except Exception:
        return True


def _counts(watch: CountWatch) -> dict[str, dict[str, object]]:
    """Every component's state and process count: ``{"x": {"state", "processes", "expected"}}``."""
    control = watch.control
    counts: dict[str, dict[str, object]] = {}
    try:
        # one pass over the process table for all, and none while nothing can have changed
        statuses = list(watch.statuses())
    except Exception:  # one component's status never stops the others'
        statuses = []
        for component in control.components():
            try:
                statuses.append(control.status(component))
            except Exception as error:
                counts[component] = {"state": "unknown", "detail": str(error)[:200]}
    for status in statuses:
        counts[status.component] = {"state": status.state, "processes": len(status.pids), "expected": status.expected}
    return counts


class Stack:
    """The simulated robot, run from a model file; a context manager that leaves no process behind."""

    def __init__(
        self,
        model_path: str | os.PathLike[str] = DEFAULT_MODEL,
        endpoint: str | None = None,
        can_port: int | None = None,
        log_dir: str | os.PathLike[str] | None = None,
        security: str | os.PathLike[str] | None = None,
        simulation: bool = True,
        namespace: str | None = None,
        link: Sequence[str] = (),
        observer_agent: bool = True,
    ) -> None:
        self.model_path = Path(model_path)
        self.namespace = check_namespace(namespace) if namespace else None
        self.link = list(link)
        #: The hub hosts the model's observers for supervisors (robot/launcher/observing.py).
        self.observer_agent = observer_agent
        self.model = load_model(self.model_path)
        self.endpoint = stack_endpoint(endpoint)
        self.security = resolve_security(security)
        check_endpoint(self.endpoint, self.security, "stack", listening=True)
        if self.link and self.security.tls is None:
            raise UsageError(
                "--link needs TLS (a security file with [tls], see mbd security init): the router "
                "this stack's router connects to is known by its certificate"
            )
        for endpoint in self.link:
            try:
                check_endpoint(endpoint, self.security, "stack")
            except UsageError as refused:
                raise UsageError(f"--link: {refused}") from None
        self.simulation = simulation
        #: This life of the stack (a new one at every :meth:`start`); its id is in every process's environment.
        self.identity: StackIdentity = new_identity(self.namespace or "")
        self.local_endpoint = self.endpoint if is_loopback(parse_endpoint(self.endpoint).host) else free_endpoint()
        self.router: RouterProcess | None = None
        self._publisher: threading.Thread | None = None
        self._publishing = threading.Event()
        self._count_watch: CountWatch | None = None
        self.can_port = can_port or free_port()
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.session: zenoh.Session | None = None
        self.sim: subprocess.Popen[bytes] | None = None
        self.control: LocalProcessControl | None = None
        self.server: ProcessControlServer | None = None
        self.order: list[str] = []
        self._tokens: _Tokens | None = None
        self._watcher: threading.Thread | None = None
        self._stopping = threading.Event()
        self._stop_lock = threading.Lock()
        #: Set when the stack stopped by itself (its hub died too often); :attr:`failure` says why.
        self.failed = threading.Event()
        self.failure = ""
        #: Monotonic times at which a dead hub was started again.
        self.hub_restarts: list[float] = []
        specs = parse_launch_specs(self.model)
        if not specs:
            raise RepairError("the model has no <launch> elements", str(self.model_path))
        self.specs = [self._adapt(spec) for spec in specs]
        check_acyclic(self.model)
        self.order = list(start_order(self.model, [s.component for s in self.specs]))

    def _env(self) -> dict[str, str]:
        """What every process of the stack finds in its environment."""
        env = {
            ENDPOINT_ENV: self.local_endpoint,
            CAN_PORT_ENV: str(self.can_port),
            SECURITY_ENV: str(self.security.source),
            **self.identity.environment(),
        }
        if self.simulation:
            env[SIMULATION_ENV] = "1"
        env[NAMESPACE_ENV] = self.namespace or ""
        return env

    def _own_identity(self, component: str) -> dict[str, str]:
        """The environment that gives ``component`` its own identity (``service-<component>``,
        :data:`mbd.robot.keys.SERVICES`): its name and password, never the stack's.  Empty for a
        component the access rules do not name, or without a stack password: it presents ``stack``."""
        if component not in ACCESS.services or self.security.none:
            return {}
        found = self.security.service_identities([component])
        identity = next(iter(found.values()), None)
        if identity is None or not identity.password:
            return {}
        return {IDENTITY_ENV: identity.name, PASSWORD_ENV: identity.password}

    def _adapt(self, spec: LaunchSpec) -> LaunchSpec:
        env = {**spec.env, **self._env(), **self._own_identity(spec.component)}
        if not self.simulation:
            env.pop(SIMULATION_ENV, None)
        token = f"robot/alive/{spec.component}"

        def token_present() -> bool:
            return self._tokens is not None and self._tokens.present(token)

        ready = Readiness.by_probe(token_present)
        return dataclasses.replace(spec, argv=spec.argv + ("--endpoint", self.local_endpoint), env=env, ready=ready)

    # -- life cycle --------------------------------------------------------
    def start(self, timeout: float = 40.0) -> None:
        """Start the hub, the simulator and every component in order.

        Raises :class:`StackUnavailableError` when a part does not come up in time.
        """
        deadline = time.monotonic() + timeout
        self.identity = new_identity(self.identity.namespace)
        self.specs = [dataclasses.replace(s, env={**s.env, **self.identity.environment()}) for s in self.specs]
        try:
            self._start_router(deadline)
            self.session = open_client(
                self.local_endpoint, role="stack", security=self.security, namespace=self.namespace or ""
            )
            self._tokens = _Tokens(self.session)
            self._start_sim(deadline)
            self.control = LocalProcessControl(self.specs, log_dir=self.log_dir)
            for wave in start_waves(self.model, self.order):
                for component in wave:
                    self.control.start(component)
                for component in wave:
                    left = max(0.5, deadline - time.monotonic())
                    if not self.control.wait_ready(component, min(left, self.control.spec(component).ready_timeout)):
                        status = self.control.status(component)
                        raise StackUnavailableError(
                            f"{component} did not become ready ({status.state} {status.detail})".strip()
                        )
            self.server = ProcessControlServer(self.session, self.control, identity=self.identity)
            self._publishing.clear()
            self._publisher = threading.Thread(target=self._publish_processes, name="launcher-processes", daemon=True)
            self._publisher.start()
            self._stopping.clear()
            self._watcher = threading.Thread(target=self._watch_router, name="launcher-hub", daemon=True)
            self._watcher.start()
        except BaseException:
            self.stop()
            raise

    def _start_router(self, deadline: float) -> None:
        listen = [self.endpoint] if self.local_endpoint == self.endpoint else [self.endpoint, self.local_endpoint]
        env = {**os.environ, **self._env()}
        observe = (self.model_path, self.local_endpoint) if self.observer_agent else None
        self.router = RouterProcess(listen, env, self.log_dir, link=self.link, observe=observe)
        try:
            self.router.start(timeout=max(1.0, deadline - time.monotonic()))
        except RuntimeError as error:
            raise StackUnavailableError(str(error)) from None

    def _watch_router(self) -> None:
        """Notice a dead hub within :data:`HUB_WATCH_PERIOD` s and start it again on the same endpoints.

        The services, the simulator and the launcher's own session are Zenoh clients
        of the hub and reconnect to the new one by themselves.  Past
        :data:`HUB_RESTARTS` restarts in :data:`HUB_RESTART_WINDOW` s the stack is
        stopped (:attr:`failed`), as a supervisor gives up on a child that keeps dying.
        """
        while not self._stopping.wait(HUB_WATCH_PERIOD):
            router = self.router
            process = router.process if router is not None else None
            if process is not None and process.poll() is None:
                continue
            now = time.monotonic()
            recent = [t for t in self.hub_restarts if now - t < HUB_RESTART_WINDOW]
            what = f"pid {process.pid}, status {process.returncode}" if process is not None else "it did not start"
            if len(recent) >= HUB_RESTARTS:
                self.failure = (
                    f"the stack's hub died again ({what}) after {len(recent)} restarts "
                    f"in {HUB_RESTART_WINDOW:g} s: stopping the stack"
                )
                log.error("%s", self.failure)
                self.failed.set()
                threading.Thread(target=self.stop, name="launcher-stop", daemon=True).start()
                return
            log.warning("the stack's hub died (%s): starting it again", what)
            if router is not None:
                router.stop()
            self.hub_restarts.append(now)
            try:
                self._start_router(time.monotonic() + 20.0)
            except StackUnavailableError as error:
                log.warning("the stack's hub did not start again: %s", error)
                continue
            if self.router is not None and self.router.process is not None:
                log.warning("the stack's hub runs again (pid %d)", self.router.process.pid)

    def refusals(self) -> list[str]:
        """What the hub refused so far (sessions, links, messages), one line each."""
        return self.router.refused() if self.router is not None else []

    def _publish_processes(self, period: float = 0.5) -> None:
        """Publish every component's process count, for process observers elsewhere (another
        host, the hub's observer agent), while a subscriber matches the key.

        One pass over the process table serves every component (``statuses``), and is made
        only when the counts can have changed (:class:`~mbd.repair.count_watch.CountWatch`);
        a counted process's end is published at once, not at the next period.  With no
        subscriber (Zenoh's matching status) nothing is read or sent, and the first count
        follows a new subscriber at once."""
        session, control = self.session, self.control
        if session is None or control is None:
            return
        publisher = session.declare_publisher(PROCESSES_KEY)
        self._count_watch = watch = CountWatch(control)
        listener = None
        try:
            listener = publisher.declare_matching_listener(lambda status: watch.wake() if status.matching else None)
        except Exception:  # a session without matching listeners: the period alone
            listener = None
        try:
            while not self._publishing.is_set():
                if _matched(publisher):
                    counts = _counts(watch)
                    publisher.put(
                        json.dumps({"at": time.time(), "stack": self.identity.to_json(), "components": counts})
                    )
                watch.wait(period)
        finally:
            if listener is not None:
                try:
                    listener.undeclare()
                except Exception:
                    pass
            publisher.undeclare()
            self._count_watch = None
            watch.close()

    def _start_sim(self, deadline: float) -> None:
        env = {**os.environ, **self._env(), **self._own_identity("sim")}
        log = subprocess.DEVNULL
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log = open(self.log_dir / "sim.log", "ab")  # type: ignore[assignment]
        self.sim = popen_dying_with_parent(  # the simulator dies with the launcher, as every service does
            [
                sys.executable,
                "-m",
                "mbd.robot.sim",
                "--endpoint",
                self.local_endpoint,
                "--can-port",
                str(self.can_port),
            ],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        while time.monotonic() < deadline:
            if self.sim.poll() is not None:
                raise StackUnavailableError(f"the simulator exited with status {self.sim.returncode}")
            try:
                with socket.create_connection(("127.0.0.1", self.can_port), timeout=0.5):
                    return
            except OSError:
                time.sleep(0.05)
        raise StackUnavailableError(f"the simulator's CAN server did not listen on port {self.can_port}")

    def stop(self) -> None:
        """Stop every component (reverse start order), then the simulator and the hub."""
        self._stopping.set()
        with self._stop_lock:
            self._stop()

    def _stop(self) -> None:
        if self._watcher is not None and self._watcher is not threading.current_thread():
            self._watcher.join(timeout=30)
        self._watcher = None
        self._publishing.set()
        watch = self._count_watch
        if watch is not None:
            watch.wake()
        if self._publisher is not None:
            self._publisher.join(timeout=5)
            self._publisher = None
        if self.server is not None:
            self.server.close()
            self.server = None
        if self.control is not None:
            for component in reversed(self.order):
                self.control.stop(component)
            self.control.close()
            self.control = None
        if self.sim is not None:
            stop_process_group(self.sim, 3)
            self.sim = None
        if self.session is not None:
            self.session.close()
            self.session = None
        if self.router is not None:
            self.router.stop()
            self.router = None

    def pids(self) -> list[int]:
        """Every live process of the stack (the simulator's and every component's)."""
        found: list[int] = []
        if self.router is not None and self.router.process is not None and self.router.process.poll() is None:
            found.append(self.router.process.pid)
        if self.sim is not None and self.sim.poll() is None:
            found.append(self.sim.pid)
        if self.control is not None:
            for component in self.control.components():
                found += list(self.control.status(component).pids)
        return found

    def healthy(self) -> bool:
        """Every component runs its expected number of processes (:attr:`mbd.repair.process_control.ComponentStatus.healthy`)."""
        if self.control is None:
            return False
        return all(status.healthy for status in self.control.statuses())

    def __enter__(self) -> Stack:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def start_stack(
    model_path: str | os.PathLike[str] = DEFAULT_MODEL,
    *,
    log_dir: str | os.PathLike[str],
    timeout: float = 150.0,
    attempts: int = 3,
) -> Stack:
    """A started :class:`Stack` on a free loopback endpoint, started again up to ``attempts``
    times in all when a service exits while starting (a loaded machine); the last error is raised.

    Attempt ``n`` writes its processes' output under ``log_dir/logs<n>``.
    """
    for attempt in range(attempts):
        stack = Stack(model_path, endpoint=free_endpoint(), log_dir=Path(log_dir) / f"logs{attempt}")
        try:
            stack.start(timeout=timeout)
            return stack
        except Exception:
            stack.stop()
            if attempt == attempts - 1:
                raise
    raise ValueError("attempts must be at least 1")
