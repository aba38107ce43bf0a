"""The unit files that run mbd at boot: ``mbd-robot.service`` and ``mbd-supervise@.service``.

The templates ship as package data (``mbd/systemd/units/``); :func:`render_units`
fills in the interpreter mbd is installed under (an absolute ``ExecStart=``, so a
virtual environment works), the configuration folder (``%E/mbd``: ``/etc/mbd`` for
the system manager, ``~/.config/mbd`` for a user's) and, for the system manager,
the account the services run as and the sandbox a reviewer expects of a daemon
(systemd.exec(5): no new privileges, a read-only system, a private ``/tmp``, no
capabilities, only the address families a Zenoh and CAN client needs; the state
directory is the one place it writes).  Both units are ``Type=notify`` with
``WatchdogSec=``: :mod:`mbd.systemd.notify` is the other half.

With a model, :func:`render_units` adds the drop-in
``mbd-supervise@<name>.service.d/model.conf`` that points the instance at that file.
"""

from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = ["UnitFile", "render_units", "instance_name", "UNIT_NAMES"]

#: The unit templates that ship with mbd.
UNIT_NAMES = ("mbd-robot.service", "mbd-supervise@.service")

_SYSTEM_HARDENING = """\
@USER@UMask=0077
NoNewPrivileges=yes
ProtectSystem=strict
ProtectHome=@PROTECT_HOME@
PrivateTmp=yes
PrivateDevices=yes
ProtectKernelTunables=yes
ProtectKernelModules=yes
ProtectKernelLogs=yes
ProtectControlGroups=yes
ProtectClock=yes
ProtectHostname=yes
RestrictNamespaces=yes
RestrictRealtime=yes
RestrictSUIDSGID=yes
LockPersonality=yes
SystemCallArchitectures=native
RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6 AF_NETLINK AF_CAN
CapabilityBoundingSet=
"""

# A user's manager cannot build most of the sandbox without user namespaces; what it can:
_USER_HARDENING = """\
UMask=0077
NoNewPrivileges=yes
"""


@dataclass(frozen=True)
class UnitFile:
    """One file to install: its path relative to the unit folder, and its text."""

    path: str
    text: str


def instance_name(name: str) -> str:
    """A model name as a unit instance name (systemd.unit(5): letters, digits, ``:_.-``)."""
    safe = re.sub(r"[^A-Za-z0-9:_.-]", "_", name).strip(".") or "model"
    return safe


def _quote(path: str) -> str:
    return f'"{path}"' if re.search(r"\s", path) else path


def _under_home(path: str) -> bool:
    real = os.path.realpath(path)
    return any(real == top or real.startswith(top + "/") for top in ("/home", "/root", "/run/user"))


def render_units(
    *,
    user: bool = False,
    run_as: str | None = "mbd",
    python: str | None = None,
    model: str | os.PathLike[str] | None = None,
    model_name: str | None = None,
) -> list[UnitFile]:
    """The unit files, filled in: for the system manager (``run_as`` the account) or a user's.

    ``python`` is the interpreter of ``ExecStart=`` (default: the running one);
    ``model``, a model file, adds its instance's drop-in (``model_name`` the instance).
    """
    interpreter = python or sys.executable
    if not os.path.isabs(interpreter):
        raise ValueError(f"the interpreter must be an absolute path, not {interpreter!r}")
    if user:
        hardening = _USER_HARDENING
    else:
        account = f"User={run_as}\nGroup={run_as}\n" if run_as else ""
        hardening = _SYSTEM_HARDENING.replace("@USER@", account).replace(
            "@PROTECT_HOME@", "read-only" if _under_home(interpreter) else "yes"
        )
    fills = {
        "@PYTHON@": _quote(interpreter),
        "@CONFIG@": "%E/mbd",
        "@WANTED_BY@": "default.target" if user else "multi-user.target",
        "@HARDENING@": hardening,
    }
    units: list[UnitFile] = []
    folder = resources.files("mbd.systemd") / "units"
    for name in UNIT_NAMES:
        text = (folder / name).read_text(encoding="utf-8")
        for mark, value in fills.items():
            text = text.replace(mark, value)
        units.append(UnitFile(name, text))
    if model is not None:
        path = Path(model).resolve()
        instance = instance_name(model_name or path.stem)
        units.append(
            UnitFile(
                f"mbd-supervise@{instance}.service.d/model.conf",
                f"# The model of the instance {instance} (written by `mbd systemd-units --model`).\n"
                f"[Service]\nEnvironment={_quote('MBD_MODEL=' + str(path))}\n",
            )
        )
    return units
