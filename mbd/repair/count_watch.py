"""Process counts that are re-read only when they can have changed, and told at once when they did.

A launcher publishes every component's state and process count twice a second for the
process observers of its stack (``robot/launcher/processes``).  Reading them is one pass
over the process table and one ``/proc/PID/stat`` read per member
(:meth:`LocalProcessControl.statuses`): about 0.6 ms of CPU on a quiet machine, 1.5 ms once
the caches went cold in the half second between two passes, the larger part of what the
launcher spends on supervision.  Yet on a running stack the counts change only when

- a counted process ends: its *pidfd* (``pidfd_open(2)``, Linux 5.3) becomes readable;
- a process starts (a component forks): the listing of ``/proc`` is no longer the same;
- the control starts, stops, readies or fails a component (:meth:`LocalProcessControl.marks`);
- a component is still starting: it becomes ready by time (``Readiness.alive``).

:class:`CountWatch` reuses the last pass while none of these happened, and :meth:`CountWatch.wait`
ends as soon as a counted process ends, so a killed component's count is published within
milliseconds instead of up to half a second later.  Without pidfds (another kernel, another
system) every call is a full pass and the wait is the timeout, as before.

What is reused is the count and the state; a status's ``detail`` (``suspended (SIGSTOP)``) is
the last pass's: stopping a process changes no count, and the counts never carry it.
"""

from __future__ import annotations

import os
import select
import sys
import threading
import time
from typing import TYPE_CHECKING, Callable, Hashable, Sequence

from mbd.repair.process_control import ComponentStatus, ProcessState

if TYPE_CHECKING:
    from mbd.repair.local_process import LocalProcessControl

__all__ = ["CountWatch", "ExitWatch", "MIN_GAP"]

#: The shortest time between two passes that a process's end starts (a component whose
#: children come and go many times a second is then read at most 20 times a second).
MIN_GAP = 0.05


def _pidfd_open(pid: int) -> int:
    try:
        opener: Callable[[int], int] = os.pidfd_open
    except AttributeError:  # not Linux, or a Python built without it
        raise OSError("pidfd_open is not available") from None
    return opener(pid)


class ExitWatch:
    """The ends of a set of processes, through their pidfds, and a wait for the first.

    :meth:`track` sets the processes (pid -> the start field of its ``/proc/PID/stat``, so that
    a pid reused between the pass that saw it and the pidfd is not taken for it); :meth:`ended`
    says whether one of them ended since; :meth:`wait` waits for that, a :meth:`wake` or a
    timeout.  One thread uses it (the launcher's count publisher); :meth:`wake` may come from any.
    """

    def __init__(self) -> None:
        self._fds: dict[int, int] = {}
        self._poll = select.poll()
        self._wake_read, self._wake_write = os.pipe()
        os.set_blocking(self._wake_read, False)
        os.set_blocking(self._wake_write, False)
        self._poll.register(self._wake_read, select.POLLIN)
        self._wake_only = select.poll()  # for a wait while an end already told is not yet read
        self._wake_only.register(self._wake_read, select.POLLIN)
        self._lock = threading.Lock()
        #: False once pidfds turned out unavailable: every :meth:`ended` is then True.
        self.supported = sys.platform.startswith("linux")
        self._stale = True

    def track(self, starts: dict[int, bytes], start_of: Callable[[int], bytes | None]) -> None:
        """Watch exactly the processes of ``starts`` from now on."""
        with self._lock:
            ended = {fd for fd, _ in self._poll.poll(0) if fd != self._wake_read}
            # no longer counted, or ended (its pid, counted again, is another process now)
            for pid in [p for p, fd in self._fds.items() if p not in starts or fd in ended]:
                fd = self._fds.pop(pid)
                self._poll.unregister(fd)
                os.close(fd)
            self._stale = not self.supported
            for pid, start in starts.items():
                if pid in self._fds or not self.supported:
                    continue
                try:
                    fd = _pidfd_open(pid)
                except ProcessLookupError:  # ended between the pass and now
                    self._stale = True
                    continue
                except OSError:  # no pidfds here (ENOSYS) or none left (EMFILE): full passes
                    self.supported = False
                    self._stale = True
                    continue
                if start_of(pid) != start:  # ended, and its pid was taken, in between
                    os.close(fd)
                    self._stale = True
                    continue
                self._fds[pid] = fd
                self._poll.register(fd, select.POLLIN)

    def ended(self) -> bool:
        """A watched process ended since :meth:`track` (or the watch cannot tell)."""
        with self._lock:
            if self._stale:
                return True
            return any(fd != self._wake_read for fd, _ in self._poll.poll(0))

    def wait(self, timeout: float, *, ends: bool = True) -> bool:
        """Wait at most ``timeout`` seconds for a watched process to end (True) or a :meth:`wake`;
        with ``ends=False`` for a wake only (an end told before stays readable until :meth:`track`)."""
        try:
            ready = (self._poll if ends else self._wake_only).poll(max(0, int(timeout * 1000)))
        except RuntimeError:  # pragma: no cover - a poll of another thread's at the same time
            time.sleep(timeout)
            return False
        if any(fd == self._wake_read for fd, _ in ready):
            try:
                while os.read(self._wake_read, 64):
                    pass
            except BlockingIOError:
                pass
        return any(fd != self._wake_read for fd, _ in ready)

    def wake(self) -> None:
        """End a :meth:`wait` now (from any thread)."""
        try:
            os.write(self._wake_write, b"w")
        except (BlockingIOError, OSError):  # full (a wake is pending anyway), or closed
            pass

    def close(self) -> None:
        with self._lock:
            for fd in self._fds.values():
                os.close(fd)
            self._fds.clear()
            for fd in (self._wake_read, self._wake_write):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._stale = True


class CountWatch:
    """A :class:`LocalProcessControl`'s statuses for counting (see the module's text).

    :attr:`passes` counts the full passes made, :attr:`calls` the calls answered; ``listing``
    lists ``/proc`` (tests pass their own).
    """

    def __init__(
        self,
        control: LocalProcessControl,
        *,
        min_gap: float = MIN_GAP,
        listing: Callable[[], list[str]] = lambda: os.listdir("/proc"),
    ) -> None:
        self.control = control
        self.listing = listing
        self.min_gap = min_gap
        self.exits = ExitWatch()
        self._last: tuple[Hashable, list[str], list[ComponentStatus]] | None = None
        self._last_pass = float("-inf")
        self._told = False  # wait() said a process ended, and no pass has read it since
        self.passes = 0
        self.calls = 0

    def statuses(self) -> Sequence[ComponentStatus]:
        """Every component's status in :meth:`LocalProcessControl.components` order."""
        self.calls += 1
        marks = self.control.marks()
        listing = self.listing()
        last = self._last
        if (
            last is not None
            and last[0] == marks
            and last[1] == listing
            and not self.exits.ended()
            and not any(s.state is ProcessState.STARTING for s in last[2])
        ):
            return last[2]
        statuses = list(self.control.statuses())
        self._told = False
        self.passes += 1
        self._last_pass = time.monotonic()
        # the processes this pass counted (another thread's pass may have counted others since)
        starts = self.control.counted_starts()
        counted = {pid: starts.get(pid, b"") for status in statuses for pid in status.pids}
        self.exits.track(counted, self.control.start_of)
        # the listing and marks from before the pass: a change during it shows at the next call
        self._last = (marks, listing, statuses)
        return statuses

    def wait(self, timeout: float) -> bool:
        """Wait at most ``timeout`` seconds, less when a counted process ends (True) or on :meth:`wake`.

        A process's end returns no sooner than :data:`MIN_GAP` after the last pass, and once:
        until :meth:`statuses` reads it, the wait is for a wake or the timeout only."""
        ended = self.exits.wait(timeout, ends=not self._told)
        if ended:
            self._told = True
            rest = self.min_gap - (time.monotonic() - self._last_pass)
            if rest > 0:
                time.sleep(rest)
        return ended

    def wake(self) -> None:
        self.exits.wake()

    def close(self) -> None:
        self.exits.close()
