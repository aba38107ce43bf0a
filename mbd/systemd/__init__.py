"""Running mbd under systemd: the sd_notify protocol and the shipped unit files.

:mod:`mbd.systemd.notify` speaks sd_notify(3) (readiness, status, the watchdog,
stopping) with the standard library alone; :mod:`mbd.systemd.units` writes the
unit files ``mbd systemd-units`` installs.
"""

from mbd.systemd.notify import Notifier

__all__ = ["Notifier"]
