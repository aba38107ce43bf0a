"""The command observer: a command exits with status 0 within a timeout.

Beyond the seed (Section 6.3): any check a user already has as a program
(``pg_isready``, ``redis-cli ping``, a script) becomes an observer, as Nagios
plugins and Kubernetes' ``exec`` probes are.  Every ``period-ms`` the command runs
on the observer's worker thread (:mod:`mbd.observers.probe`): split like a shell
would split it, but run without a shell (``python`` is the interpreter running
mbd, as in ``<launch>``), in its own process group, with no standard input; its
output is read up to :data:`MAX_OUTPUT_BYTES` and the rest discarded; when it has
not exited after ``timeout-ms`` its whole group is killed (false).  Exit status 0
is true, anything else false.  Yields ``correct(<connection>)``.
"""

from __future__ import annotations

import os
import selectors
import shlex
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import ClassVar

from mbd.models.model import Declaration, Model
from mbd.observers.probe import Outcome, ProbeObserver
from mbd.repair.launch import resolve_command
from mbd.repair.local_process import popen_dying_with_parent

__all__ = ["CommandObserver", "MAX_OUTPUT_BYTES"]

#: The most of a command's output kept (bytes); the rest is read and discarded.
MAX_OUTPUT_BYTES = 64 * 1024


def _kill_group(process: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


class CommandObserver(ProbeObserver):
    """``<observer kind="command" connection="db" command="pg_isready -h 127.0.0.1" period-ms="1000"
    timeout-ms="2000" [cwd="."]/>``."""

    kind: ClassVar[str] = "command"
    attributes: ClassVar[frozenset[str]] = ProbeObserver.attributes | {"command", "cwd"}
    DEFAULT_PERIOD_MS: ClassVar[float] = 1000.0
    DEFAULT_TIMEOUT_MS: ClassVar[float] = 2000.0

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        text = self.text("command")
        try:
            words = shlex.split(text)
        except ValueError as problem:
            raise self.error(f"command={text!r} does not split into words: {problem}") from None
        if not words:
            raise self.error('command="" is empty')
        self.argv = resolve_command(words)
        cwd = self.optional("cwd")
        if cwd is not None and not os.path.isabs(cwd) and model is not None and model.source:
            cwd = str(Path(model.source).resolve().parent / cwd)
        if cwd is not None and not os.path.isdir(cwd):
            raise self.error(f"cwd={cwd!r} is not a folder")
        self.cwd = cwd
        #: The output of the last run (at most MAX_OUTPUT_BYTES).
        self.output = b""
        self._lock = threading.Lock()
        self._running: subprocess.Popen[bytes] | None = None
        self._closing = False

    def probe(self) -> Outcome:
        deadline = time.monotonic() + self.timeout
        with self._lock:
            if self._closing:
                return False, "shutting down"
            try:
                process = popen_dying_with_parent(
                    self.argv,
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                    cwd=self.cwd,
                )
            except OSError as problem:
                return False, f"{self.argv[0]}: {problem.strerror or problem}"
            self._running = process
        kept = bytearray()
        try:
            assert process.stdout is not None
            with selectors.DefaultSelector() as selector:
                selector.register(process.stdout, selectors.EVENT_READ)
                while True:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        _kill_group(process)
                        process.wait()
                        return False, f"{shlex.join(self.argv)}: no exit within {self.timeout * 1000:g} ms"
                    if not selector.select(left):
                        continue
                    chunk = os.read(process.stdout.fileno(), 65536)
                    if not chunk:
                        break
                    if len(kept) < MAX_OUTPUT_BYTES:
                        kept += chunk[: MAX_OUTPUT_BYTES - len(kept)]
            try:
                status = process.wait(max(0.001, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                _kill_group(process)
                process.wait()
                return False, f"{shlex.join(self.argv)}: no exit within {self.timeout * 1000:g} ms"
            _kill_group(process)  # what it left running in its group does not outlive the probe
            if status == 0:
                return True, ""
            return False, f"{shlex.join(self.argv)}: exit status {status}"
        finally:
            self.output = bytes(kept)
            if process.stdout is not None:
                process.stdout.close()
            with self._lock:
                self._running = None

    def shutdown(self) -> None:
        with self._lock:
            self._closing = True
            running = self._running
        if running is not None:
            _kill_group(running)
        super().shutdown()
        self._closing = False
