"""The stack's hub as a process of its own, and the refusals it logs.

``python -m mbd.robot.launcher.router --listen E [--listen E2] [--link E3 ...]
[--base-station]`` opens the Zenoh router of :func:`mbd.robot.transport.router_config`
(TLS, user/password and access control from the security in force, for the robot
of ``$MBD_NAMESPACE`` or, with ``--base-station``, for every robot), connects it to
the routers of ``--link`` and prints ``ready`` once it listens.
Zenoh itself enforces the security and logs what it refuses: a session without
credentials or with a wrong password (its user/password extension), a TLS link
whose certificate is missing or signed by another CA (its TLS link), a message
the access rules forbid (its access-control interceptor).  The hub keeps only the
refusal lines of that log and writes them without ever blocking (:class:`LogSink`), so
that a launcher that stops reading never stops the bus.  :class:`RouterProcess`
starts the hub, reads that log and keeps each refusal as one line
(:attr:`RouterProcess.refusals`, bounded to :data:`REFUSALS_KEPT`), written to
the stack's log and to ``refusals.log`` in its log folder.
"""

from __future__ import annotations

import argparse
import collections
import logging
import os
import re
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO, Sequence

from mbd.repair.local_process import popen_dying_with_parent, stop_process_group

__all__ = ["RouterProcess", "RefusalFilter", "LogSink", "refusal", "REFUSALS_KEPT", "LOG_FILTER", "main"]

#: How many refusals a stack keeps in memory (the log file keeps them all).
REFUSALS_KEPT = 200
#: Zenoh's log filter in the hub: warnings, plus the decisions of authentication and access control.
LOG_FILTER = (
    "warn,zenoh::net::routing::interceptor::access_control=trace,zenoh_transport::unicast::establishment::accept=debug"
)
#: What occurs in every line :func:`refusal` recognises (a batch without any is skipped whole).
REFUSAL_MARKERS = (b"is unauthorized to", b"UsrPwd extension", b"zenoh_link_tls", b"quic")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_WHO = re.compile(r"Username\((?P<user>[^)]*)\)")
_DENIED = re.compile(r"is unauthorized to (?P<what>\w+) \((?P<flow>\w+)\) on (?P<key>\S+)")
log = logging.getLogger("mbd.robot.launcher.router")


def refusal(line: str) -> tuple[str, str] | None:
    """One line of the hub's Zenoh log as ``(group, refusal)``, or None when it is not one.

    ``group`` is who and on which key (access control only): Zenoh evaluates every
    message kind at once when a session declares something on a new key, so a
    run of lines of one group naming several kinds is an evaluation, not a request
    (:class:`RefusalFilter`).  Egress lines are the hub withholding data, not a
    request refused, and are left out.
    """
    text = _ANSI.sub("", line)
    if "is unauthorized to" in text:
        denied = _DENIED.search(text)
        if denied is None or denied.group("flow") != "ingress":
            return None
        who = _WHO.search(text)
        user = who.group("user") if who else "an unauthenticated session"
        key = denied.group("key").rstrip(".,")
        zid = text.split("access_control: ", 1)[-1].split(" ", 1)[0]
        return f"{zid} {key}", f"access control refused {user}: {denied.group('what').lower()} on {key}"
    if "UsrPwd extension" in text and "Expected extension" in text:
        return "", "authentication refused a session that presented no credentials"
    if "UsrPwd extension" in text and "nvalid" in text:
        return "", "authentication refused a session with a wrong user or password"
    if ("zenoh_link_tls" in text or "quic" in text) and (
        "certificate" in text or "alert" in text or "acceptor failed" in text
    ):
        reason = text.split(": ", 1)[-1].split(" Hint:")[0].split(" at /")[0].strip()
        return "", f"TLS refused a link: {reason}"
    return None


class RefusalFilter:
    """Turns the hub's log lines into refusals: one request refused, not a declaration evaluated.

    Access-control lines of one group (session and key) within :attr:`WINDOW` of
    each other are held together; a group of one line is a refused request, a
    longer one is Zenoh evaluating a declaration and is dropped.
    """

    #: A group is complete when this many seconds passed since its first line.
    WINDOW = 0.05

    def __init__(self) -> None:
        self._group = ""
        self._held: list[str] = []
        self._since = 0.0

    def feed(self, line: str, now: float) -> list[str]:
        """The refusals this line (read at ``now``, monotonic seconds) completes, possibly none."""
        found = refusal(line)
        if found is None:
            return self.flush() if self._held and now - self._since > self.WINDOW else []
        group, text = found
        if group and group == self._group and now - self._since <= self.WINDOW:
            self._held.append(text)
            return []
        done = self.flush()
        if group:
            self._group, self._held, self._since = group, [text], now
            return done
        return done + [text]

    def flush(self) -> list[str]:
        """The refusal held, if its group is complete (call when the log is quiet)."""
        held, self._held, self._group = self._held, [], ""
        return held if len(held) == 1 else []


class RouterProcess:
    """The hub process of a stack; :meth:`start`, :meth:`stop`; refusals as they come."""

    def __init__(
        self,
        listen: Sequence[str],
        env: dict[str, str],
        log_dir: Path | None = None,
        link: Sequence[str] = (),
        base_station: bool = False,
        observe: tuple[Path, str] | None = None,
    ) -> None:
        self.listen = list(listen)
        self.link = list(link)
        self.base_station = base_station
        #: The model and the stack's endpoint of the observer agent the hub hosts (None: none).
        self.observe = observe
        self.env = env
        self.log_dir = log_dir
        self.refusals: collections.deque[str] = collections.deque(maxlen=REFUSALS_KEPT)
        self.process: subprocess.Popen[bytes] | None = None
        self._ready = threading.Event()
        self._failure = ""
        self._reader: threading.Thread | None = None
        self._lock = threading.Lock()

    def start(self, timeout: float = 20.0) -> None:
        """Start the hub and wait until it listens; RuntimeError with Zenoh's reason when it cannot."""
        argv = [sys.executable, "-m", "mbd.robot.launcher.router"]
        for endpoint in self.listen:
            argv += ["--listen", endpoint]
        for endpoint in self.link:
            argv += ["--link", endpoint]
        if self.base_station:
            argv.append("--base-station")
        if self.observe is not None:
            argv += ["--observe", str(self.observe[0]), "--observe-endpoint", self.observe[1]]
        env = {k: v for k, v in self.env.items() if k != "RUST_LOG"}
        self.process = popen_dying_with_parent(  # the hub dies with its launcher, as every service does
            argv,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self._reader = threading.Thread(target=self._read, args=(self.process.stdout,), name="router-log", daemon=True)
        self._reader.start()
        deadline = time.monotonic() + timeout
        while not self._ready.wait(0.05):
            if self.process.poll() is not None or time.monotonic() > deadline:
                self._reader.join(timeout=1)
                self.stop()
                raise RuntimeError(self._failure or "the stack's Zenoh router did not start")

    def _read(self, stream: IO[bytes] | None) -> None:
        if stream is None:
            return
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = open(self.log_dir / "refusals.log", "a", encoding="utf-8")
        filtering = RefusalFilter()
        pending = b""
        descriptor = stream.fileno()
        try:
            while True:
                readable, _, _ = select.select([descriptor], [], [], 0.2)
                if not readable:
                    self._record(filtering.flush(), out)
                    continue
                chunk = os.read(descriptor, 65536)
                if not chunk:
                    self._record(filtering.flush(), out)
                    return
                *lines, pending = (pending + chunk).split(b"\n")
                for raw in lines:
                    line = raw.decode("utf-8", "replace")
                    if not self._ready.is_set():
                        if line.strip() == "ready":
                            self._ready.set()
                            continue
                        if line.startswith("error:"):
                            self._failure = line[len("error:") :].strip()
                            continue
                    if line.startswith("dropped ") and line.endswith(" log lines"):
                        self._record([f"the hub {line} (its log had no room)"], out)
                        continue
                    self._record(filtering.feed(line, time.monotonic()), out)
        finally:
            if out is not None:
                out.close()

    def _record(self, refusals: list[str], out: IO[str] | None) -> None:
        for found in refusals:
            with self._lock:
                self.refusals.append(found)
            log.warning("%s", found)
            if out is not None:
                out.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {found}\n")
                out.flush()

    def refused(self) -> list[str]:
        """The refusals logged so far (the last :data:`REFUSALS_KEPT`)."""
        with self._lock:
            return list(self.refusals)

    def stop(self) -> None:
        if self.process is None:
            return
        if self.process.poll() is None:
            stop_process_group(self.process, 5)
        if self._reader is not None:
            self._reader.join(timeout=2)
        self.process = None


class LogSink:
    """Zenoh's log, filtered inside the hub, to a stream that drops rather than blocks.

    Zenoh writes its log synchronously to file descriptor 1; a reader that stops
    draining it (a launcher under SIGSTOP) would block the hub in a write.  The sink
    points descriptor 1 at a private pipe (its write end non-blocking, so Zenoh drops
    a line rather than waiting) read by a thread of the hub itself, which keeps only
    the lines :func:`refusal` recognises and writes them to ``out`` (the launcher),
    non-blocking as well: a line the launcher has no room for is dropped and counted
    (:attr:`dropped`), said on the next line that fits.  Descriptor 2 goes to
    ``/dev/null`` so that a failed log write has nowhere to block either.
    """

    #: The private pipe's capacity (bytes): about a second of trace log at its busiest.
    PIPE_SIZE = 1 << 20
    #: Seconds between two reads of the pipe (a fraction of what it holds at the busiest).
    READ_PAUSE = 0.1

    def __init__(self, out: int) -> None:
        import fcntl

        self.out = os.dup(out)
        self.dropped = 0
        self._pending = ""
        read, write = os.pipe()
        try:
            fcntl.fcntl(write, fcntl.F_SETPIPE_SZ, self.PIPE_SIZE)
        except OSError:  # a lower system limit: the default size still drops rather than blocks
            pass
        for descriptor in (write, self.out):
            fcntl.fcntl(descriptor, fcntl.F_SETFL, fcntl.fcntl(descriptor, fcntl.F_GETFL) | os.O_NONBLOCK)
        sys.stdout.flush()
        os.dup2(write, 1)
        os.close(write)
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
        os.close(null)
        self._read_end = read
        self._thread = threading.Thread(target=self._pump, name="router-log-sink", daemon=True)
        self._thread.start()

    def say(self, line: str) -> bool:
        """Write one line to ``out`` without blocking; False (and counted) when it was dropped."""
        if self.dropped:
            line = f"dropped {self.dropped} log lines\n{line}"
        data = (line.rstrip("\n") + "\n").encode("utf-8", "replace")
        try:
            written = os.write(self.out, data)
        except BlockingIOError:
            self.dropped += 1
            return False
        except OSError:  # the launcher is gone: nothing to say it to
            self.dropped += 1
            return False
        if written < len(data):  # the rest of a line never blocks either; end it so the next one parses
            try:
                os.write(self.out, b"\n")
            except OSError:
                pass
        self.dropped = 0
        return True

    def _pump(self) -> None:
        # Zenoh traces every access-control decision (about 450 lines a second on the idle
        # robot stack, nearly all "is authorized"): the sink reads them in batches, a pause of
        # READ_PAUSE between two reads (the pipe holds seconds of log), and looks at the
        # lines of a batch only when one of the refusal markers occurs in it.
        pending = b""
        while True:
            try:
                chunk = os.read(self._read_end, self.PIPE_SIZE)
            except OSError:
                return
            if not chunk:
                return
            data = pending + chunk
            cut = data.rfind(b"\n") + 1
            complete, pending = data[:cut], data[cut:]
            if len(pending) > 65536:  # a line that never ends is no refusal
                pending = b""
            if any(marker in complete for marker in REFUSAL_MARKERS):
                for raw in complete.split(b"\n"):
                    line = raw.decode("utf-8", "replace")
                    if refusal(line) is not None:
                        self.say(_ANSI.sub("", line))
            time.sleep(self.READ_PAUSE)


def main(argv: list[str] | None = None) -> int:
    import zenoh

    from mbd.errors import MbdError
    from mbd.namespace import current_namespace
    from mbd.robot.transport import router_config
    from mbd.security.zenoh_config import remove_user_dictionaries

    parser = argparse.ArgumentParser(prog="python -m mbd.robot.launcher.router", description=__doc__.splitlines()[0])
    parser.add_argument("--listen", action="append", required=True, help="endpoint to listen on (repeatable)")
    parser.add_argument("--link", action="append", default=[], help="another router to connect to (repeatable)")
    parser.add_argument("--base-station", action="store_true", help="route every robot's keys, serve none")
    parser.add_argument("--observe", metavar="MODEL", help="host the observer agent of this model's observers")
    parser.add_argument("--observe-endpoint", metavar="E", help="the stack's endpoint on its processes' command lines")
    args = parser.parse_args(argv)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    sink = LogSink(1)
    zenoh.init_log_from_env_or(LOG_FILTER)
    try:
        namespace = "*" if args.base_station else current_namespace()
        session = zenoh.open(router_config(args.listen, namespace=namespace, link=args.link))
    except MbdError as error:
        _say_blocking(sink, f"error: {error}")
        return 2
    except zenoh.ZError as error:
        reason = "the address is in use" if "in use" in str(error) else str(error).split(" at ")[0]
        _say_blocking(sink, f"error: cannot listen on {', '.join(args.listen)}: {reason}")
        return 2
    agent = None
    if args.observe:
        from mbd.robot.launcher.observing import host_agent

        agent = host_agent(session, args.observe, args.observe_endpoint or args.listen[-1])
    remove_user_dictionaries()  # Zenoh read the passwords: no file outlives the hub, even SIGKILLed
    _say_blocking(sink, "ready")
    try:
        done.wait()
    finally:
        if agent is not None:
            agent.stop()
        session.close()
    return 0


def _say_blocking(sink: LogSink, line: str, timeout: float = 10.0) -> None:
    """Say a line the launcher must read (``ready``, ``error:``): retried for ``timeout`` s, then dropped."""
    deadline = time.monotonic() + timeout
    while not sink.say(line) and time.monotonic() < deadline:
        time.sleep(0.01)


if __name__ == "__main__":
    sys.exit(main())
