"""``mbd security init DIR [--host H ...]``: a CA, certificates and the matching security file.

See :mod:`mbd.security.pki`; the file it writes is the one ``--security FILE``
(or ``$MBD_SECURITY``) takes everywhere.
"""

from __future__ import annotations

import argparse

from mbd.cli.common import Subcommands
from mbd.security.pki import IDENTITIES, init_security

__all__ = ["register", "run"]


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "security",
        help="set up the security of the Zenoh links",
        description="Make a CA, certificates for every identity and a matching security file.",
    )
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    init = actions.add_parser("init", help="make a CA, certificates and security.toml in DIR")
    init.add_argument("folder", metavar="DIR")
    init.add_argument(
        "--host",
        action="append",
        default=[],
        metavar="H",
        help="a name or address the stack is reached at (repeatable; localhost is always in)",
    )
    init.add_argument("--days", type=int, default=825, help="validity of the certificates (default 825)")
    init.add_argument(
        "--robot",
        action="append",
        default=[],
        metavar="NAME",
        help="a robot (namespace) of the fleet: its own identity supervisor-NAME controls it only (repeatable)",
    )
    init.add_argument("--force", action="store_true", help="replace an existing security.toml")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    path = init_security(args.folder, args.host, args.days, args.force, args.robot)
    names = [*IDENTITIES, *(f"supervisor-{robot}" for robot in dict.fromkeys(args.robot))]
    print(f"wrote {path} with a CA and certificates for {', '.join(names)}")
    print(f"use it everywhere: --security {path}  (or MBD_SECURITY={path})")
    for line in WHO_MAY_DO_WHAT:
        print(line)
    return 0


#: What each identity may do on the stack's hub (Zenoh access control, docs/security.md).
WHO_MAY_DO_WHAT = (
    "  stack              the launcher and its hub: every key of the stack",
    "  service-COMPONENT  each service's own (service-CAN, service-MO, ..., service-sim), its password derived",
    "                     from stack's by the launcher: puts only on its own keys, serves only its own queryables",
    "                     and liveliness token, queries only the methods it calls; reads the data",
    "  supervisor, operator  read the data, control the stack (launcher, fault hooks, repair actions),"
    " serve robot/supervisor/",
    "  observer           reads the data and the read-only queryables, nothing else",
)
