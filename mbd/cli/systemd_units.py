"""``mbd systemd-units [--user] [--model M] -o DIR``: write the unit files that run mbd at boot.

Writes ``mbd-robot.service`` and ``mbd-supervise@.service`` (and, with
``--model``, the drop-in that points ``mbd-supervise@<name>`` at that model) into
DIR, each atomically, then prints the commands that install and enable them.
See :mod:`mbd.systemd.units` for what the units hold.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from mbd.cli.common import Subcommands
from mbd.errors import UsageError

__all__ = ["register", "run"]


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "systemd-units",
        help="write systemd unit files for mbd robot and mbd supervise",
        description="Write mbd-robot.service and mbd-supervise@.service (Type=notify, watchdog, sandboxed).",
    )
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="folder to write the units into")
    parser.add_argument("--user", action="store_true", help="units for a user's service manager (systemctl --user)")
    parser.add_argument(
        "--model",
        default=None,
        metavar="MODEL",
        help="also write the drop-in that makes mbd-supervise@<model name> supervise MODEL",
    )
    parser.add_argument(
        "--run-as", default="mbd", metavar="USER", help="account of the system units (default mbd; '' for root)"
    )
    parser.add_argument(
        "--python",
        default=None,
        metavar="PATH",
        help="interpreter of ExecStart= (default: the one running this command)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from mbd.repair.history import atomic_write_text
    from mbd.systemd.units import instance_name, render_units

    folder = Path(args.output)
    if not folder.is_dir():
        raise UsageError(f"-o {args.output}: no such folder")
    if args.python is not None and not os.path.isabs(args.python):
        raise UsageError(f"--python {args.python}: must be an absolute path")
    name = None
    if args.model is not None:
        from mbd.models.reader import load_model

        name = instance_name(load_model(args.model).name)
    units = render_units(
        user=args.user, run_as=args.run_as or None, python=args.python, model=args.model, model_name=name
    )
    for unit in units:
        target = folder / unit.path
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(target, unit.text)
            os.chmod(target, 0o644)
        except OSError as error:
            raise UsageError(f"cannot write {target}: {error.strerror}") from None
        print(f"wrote {target}")
    where = "~/.config/systemd/user" if args.user else "/etc/systemd/system"
    ctl = "systemctl --user" if args.user else "systemctl"
    instance = f"mbd-supervise@{name}.service" if name else "mbd-supervise@<model>.service"
    same = folder.resolve() == Path(os.path.expanduser(where)).resolve()
    print(f"install: {'' if same else f'cp -r {folder}/* {where}/ && '}{ctl} daemon-reload", file=sys.stdout)
    print(f"enable:  {ctl} enable --now mbd-robot.service {instance}", file=sys.stdout)
    return 0
