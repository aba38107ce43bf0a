"""Does the supervised stack answer?  A probe the supervisor's loop asks before it diagnoses.

A supervisor that diagnoses while its stack's hub or launcher is stalled or dead
sees every observation go stale at once and blames the components (a wrong
diagnosis of everything that publishes), then fails to repair.  What the most
trusted supervisors do instead (Erlang/OTP's links, systemd's watchdog) is tell
"the child misbehaves" from "the channel is gone": here :class:`StackProbe` asks
the stack a cheap read-only question every :attr:`StackProbe.period` seconds on a
thread of its own; when no answer came for :attr:`StackProbe.grace` seconds the
stack is *unavailable*: the loop diagnoses nothing, its health is unknown, and it
says so once (:class:`~mbd.events.StackUnavailable`), then once more
when the stack answers again (:class:`~mbd.events.StackBack`).

An answer that is an error (a launcher that says it is busy) is an answer: the
stack is there.  Only silence (:class:`mbd.errors.StackUnavailableError`, or any
other failure to get an answer) counts.

A stack that speaks on its own need not be asked: our launcher publishes its process
counts twice a second while someone listens (``robot/launcher/processes``), through
the same hub, so each of its samples is as good an answer as one to a question
(:meth:`StackProbe.heard`), and the probe asks only after :attr:`StackProbe.quiet`
seconds without any.  Asking four times a second cost the launcher, the hub and the
supervisor about 0.75 % of a core together (docs/supervisor.md); a launcher that
publishes nothing is asked as before.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable

from mbd.errors import LauncherError, StackUnavailableError

__all__ = ["StackProbe", "PROBE_PERIOD", "PROBE_GRACE", "JUDGE_WITHIN", "HEARD_QUIET"]

#: Seconds between two questions to the stack.
PROBE_PERIOD = 0.25
#: Seconds without an answer after which the stack is unavailable.
PROBE_GRACE = 1.0
#: Seconds since the stack's last answer past which the supervisor judges nothing (three questions):
#: the observers in its own process see a stalled hub's silence as lost data within a period or
#: two, and a diagnosis must not be made of it before the probe calls the stack unavailable.
JUDGE_WITHIN = 0.75
#: Seconds after the stack was last heard from on its own (:meth:`StackProbe.heard`) before the
#: probe asks again: the launcher's counts come every 0.5 s, so a question follows a late one only.
HEARD_QUIET = 0.6


class StackProbe:
    """Asks ``ask()`` (raises when nobody answers) every ``period`` s; :meth:`answering` says
    whether an answer came within the last ``grace`` s.  ``on_change(answering, detail, silent)``
    is called each time that changes (``silent``: seconds without answer), on the probe's thread
    or on the thread that called :meth:`heard`.  While the stack is heard from on its own at
    least every ``quiet`` seconds, nothing is asked."""

    def __init__(
        self,
        ask: Callable[[], Any],
        *,
        period: float = PROBE_PERIOD,
        grace: float = PROBE_GRACE,
        clock: Callable[[], float] = time.monotonic,
        on_change: Callable[[bool, str, float], None] | None = None,
        quiet: float = HEARD_QUIET,
    ) -> None:
        self.ask = ask
        self.period = period
        self.grace = grace
        self.quiet = quiet
        #: How old the last answer may be for the supervisor to judge (:data:`JUDGE_WITHIN`).
        self.judge_within = min(JUDGE_WITHIN, grace)
        self.clock = clock
        self.on_change = on_change
        self._last_answer = clock()
        self._answering = True
        self._silent_since: float | None = None
        self._detail = ""
        self._heard_at: float | None = None  # when the stack last spoke on its own
        #: How many questions were asked (a stack heard from on its own is asked none).
        self.asked = 0
        #: How many times the stack was found silent (each said once through ``on_change``).
        self.silences = 0
        self._lock = threading.Lock()
        self._saying = threading.Lock()  # one verdict at a time, said in the order it was reached
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> StackProbe:
        self._thread = threading.Thread(target=self._run, name="mbd-stack-probe", daemon=True)
        self._thread.start()
        return self

    #: Seconds :meth:`close` waits for the probe's thread (a question in flight has its own timeout).
    join_timeout = 10.0

    def close(self) -> None:
        """Stop asking and wait for the probe's thread to end."""
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(self.join_timeout)

    def answering(self) -> bool:
        """True while the stack answered within the last ``grace`` seconds (as last judged)."""
        with self._lock:
            return self._answering

    def fresh(self, now: float | None = None, within: float | None = None) -> bool:
        """True when the last answer is at most ``within`` (default ``grace``) seconds old:
        observations may be trusted."""
        now = self.clock() if now is None else now
        limit = self.grace if within is None else within
        with self._lock:
            return self._answering and now - self._last_answer <= limit

    def heard(self) -> None:
        """The stack spoke on its own (a sample of its launcher through its hub): an answer now."""
        now = self.clock()
        with self._lock:
            self._heard_at = now
        self._judge(True, "", now)

    def due(self, now: float | None = None) -> bool:
        """True when a question is due: the stack was not heard from within the last ``quiet`` s."""
        now = self.clock() if now is None else now
        with self._lock:
            return self._heard_at is None or now - self._heard_at >= self.quiet

    def check(self) -> None:
        """Ask once and update the verdict (what the thread does every period, when :meth:`due`)."""
        self.asked += 1
        try:
            self.ask()
            answered, detail = True, ""
        except StackUnavailableError as error:  # silence
            answered, detail = False, error.message
        except LauncherError:  # an answer, even an error one ("busy"): the stack is there
            answered, detail = True, ""
        except Exception as error:  # a closed session, anything else: no answer
            answered, detail = False, f"{type(error).__name__}: {error}"
        self._judge(answered, detail, self.clock())

    def _judge(self, answered: bool, detail: str, now: float) -> None:
        with self._saying:
            self._judge_locked(answered, detail, now)

    def _judge_locked(self, answered: bool, detail: str, now: float) -> None:
        changed: tuple[bool, str, float] | None = None
        with self._lock:
            if answered:
                self._last_answer = now
                if not self._answering:
                    silent = now - (self._silent_since or now)
                    self._answering, self._silent_since = True, None
                    changed = (True, "", silent)
            else:
                self._detail = detail
                if self._answering and now - self._last_answer > self.grace:
                    self._answering, self._silent_since = False, self._last_answer
                    self.silences += 1
                    changed = (False, detail, now - self._last_answer)
        if changed is not None and self.on_change is not None:
            self.on_change(*changed)

    def _run(self) -> None:
        while not self._stop.is_set():
            started = self.clock()
            if self.due(started):
                self.check()
            self._stop.wait(max(0.0, self.period - (self.clock() - started)))
