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
served over Zenoh (:mod:`robot.launcher.server`) for supervisors elsewhere.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Sequence

import zenoh

from mbd.errors import RepairError, StackUnavailableError
from mbd.models.dependencies import check_acyclic, start_order, start_waves
from mbd.models.reader import load_model
from mbd.repair.launch import LaunchSpec, Readiness, parse_launch_specs
from mbd.repair.local_process import LocalProcessControl, popen_dying_with_parent
from observers.session import free_port
from robot.keys import CAN_PORT_ENV, ENDPOINT_ENV
from robot.launcher.server import ProcessControlServer
from robot.transport import open_router, stack_endpoint
from sam_models import model_path

__all__ = ["DEFAULT_MODEL", "Stack"]

#: The live robot stack's model, shipped as package data.
DEFAULT_MODEL = model_path("msl.xml")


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


class Stack:
    """The simulated robot, run from a model file; a context manager that leaves no process behind."""

    def __init__(
        self,
        model_path: str | os.PathLike[str] = DEFAULT_MODEL,
        endpoint: str | None = None,
        can_port: int | None = None,
        log_dir: str | os.PathLike[str] | None = None,
    ) -> None:
        self.model_path = Path(model_path)
        self.model = load_model(self.model_path)
        self.endpoint = stack_endpoint(endpoint)
        self.can_port = can_port or free_port()
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.session: zenoh.Session | None = None
        self.sim: subprocess.Popen[bytes] | None = None
        self.control: LocalProcessControl | None = None
        self.server: ProcessControlServer | None = None
        self.order: list[str] = []
        self._tokens: _Tokens | None = None
        specs = parse_launch_specs(self.model)
        if not specs:
            raise RepairError("the model has no <launch> elements", str(self.model_path))
        self.specs = [self._adapt(spec) for spec in specs]
        check_acyclic(self.model)
        self.order = list(start_order(self.model, [s.component for s in self.specs]))

    def _adapt(self, spec: LaunchSpec) -> LaunchSpec:
        env = {**spec.env, ENDPOINT_ENV: self.endpoint, CAN_PORT_ENV: str(self.can_port)}
        token = f"robot/alive/{spec.component}"

        def token_present() -> bool:
            return self._tokens is not None and self._tokens.present(token)

        ready = Readiness.by_probe(token_present)
        return dataclasses.replace(spec, argv=spec.argv + ("--endpoint", self.endpoint), env=env, ready=ready)

    # -- life cycle --------------------------------------------------------
    def start(self, timeout: float = 40.0) -> None:
        """Start the hub, the simulator and every component in order.

        Raises :class:`StackUnavailableError` when a part does not come up in time.
        """
        deadline = time.monotonic() + timeout
        try:
            self.session = open_router(self.endpoint)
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
                        raise StackUnavailableError(f"{component} did not become ready ({status.state} {status.detail})".strip())
            self.server = ProcessControlServer(self.session, self.control)
        except BaseException:
            self.stop()
            raise

    def _start_sim(self, deadline: float) -> None:
        env = {**os.environ, ENDPOINT_ENV: self.endpoint, CAN_PORT_ENV: str(self.can_port)}
        log = subprocess.DEVNULL
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log = open(self.log_dir / "sim.log", "ab")  # type: ignore[assignment]
        self.sim = popen_dying_with_parent(  # the simulator dies with the launcher, as every service does
            [sys.executable, "-m", "robot.sim", "--endpoint", self.endpoint, "--can-port", str(self.can_port)],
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
        if self.server is not None:
            self.server.close()
            self.server = None
        if self.control is not None:
            for component in reversed(self.order):
                self.control.stop(component)
            self.control.close()
            self.control = None
        if self.sim is not None:
            try:
                os.killpg(self.sim.pid, signal.SIGTERM)
                self.sim.wait(timeout=3)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.sim.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.sim.wait()
            self.sim = None
        if self.session is not None:
            self.session.close()  # type: ignore[no-untyped-call]
            self.session = None

    def pids(self) -> list[int]:
        """Every live process of the stack (the simulator's and every component's)."""
        found: list[int] = []
        if self.sim is not None and self.sim.poll() is None:
            found.append(self.sim.pid)
        if self.control is not None:
            for component in self.control.components():
                found += list(self.control.status(component).pids)
        return found

    def healthy(self) -> bool:
        """Every component runs its expected number of processes."""
        if self.control is None:
            return False
        for component in self.control.components():
            status = self.control.status(component)
            if status.state != "running" or len(status.pids) != status.expected:
                return False
        return True

    def __enter__(self) -> "Stack":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
