"""Write a runnable copy of the web stack example: free ports, configurations, the model.

    python sam_models/web_stack/prepare.py [FOLDER] [--run [SUPERVISE OPTIONS...]]

Chooses three free loopback ports (nginx, the backend, Redis) now, writes
``nginx.conf``, ``redis.conf`` and ``web_stack.xml`` into FOLDER (default: a new
temporary folder) from the ``*.template`` files beside this script, and prints the
command that supervises the stack.  With ``--run`` it runs that command
(``mbd supervise FOLDER/web_stack.xml --launch`` and the options that follow).
Needs ``nginx`` and ``redis-server`` (Debian packages ``nginx`` and ``redis-server``);
when one is missing it says which package to install and exits with status 2.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: The programs the stack runs, and the Debian package of each.
PROGRAMS = {"nginx": "nginx", "redis-server": "redis-server"}
_SEARCH = os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/usr/local/sbin", "/sbin"])


def find_program(name: str) -> str:
    """The absolute path of ``name`` (``/usr/sbin`` searched too); SystemExit naming its package."""
    found = shutil.which(name, path=_SEARCH)
    if found is None:
        raise SystemExit(
            f"prepare.py: {name} is not installed: install the Debian package {PROGRAMS[name]!r}"
            f" (apt-get install {PROGRAMS[name]})"
        )
    return found


def free_ports(count: int) -> list[int]:
    """``count`` different TCP ports on 127.0.0.1 that are free right now."""
    sockets = []
    try:
        for _ in range(count):
            probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            probe.bind(("127.0.0.1", 0))
            sockets.append(probe)
        return [int(s.getsockname()[1]) for s in sockets]
    finally:
        for probe in sockets:
            probe.close()


def _write(path: Path, text: str) -> None:
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(text, encoding="utf-8")
    os.replace(temporary, path)


def prepare(folder: Path) -> Path:
    """Write the stack's files into ``folder``; the model's path."""
    folder = folder.resolve()
    (folder / "nginx-temp").mkdir(parents=True, exist_ok=True)
    nginx_port, backend_port, redis_port = free_ports(3)
    values = {
        "folder": str(folder),
        "nginx_port": nginx_port,
        "backend_port": backend_port,
        "redis_port": redis_port,
        "nginx": find_program("nginx"),
        "redis_server": find_program("redis-server"),
        "backend": str(HERE / "backend.py"),
        "answers": str(HERE / "answers.py"),
        "python": sys.executable,
    }
    for name in ("nginx.conf", "redis.conf", "web_stack.xml"):
        template = (HERE / f"{name}.template").read_text(encoding="utf-8")
        _write(folder / name, template.format(**values))
    print(
        f"site: http://127.0.0.1:{nginx_port}/api/visits  backend: 127.0.0.1:{backend_port}"
        f"  redis: 127.0.0.1:{redis_port}",
        file=sys.stderr,
    )
    return folder / "web_stack.xml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write a runnable copy of the web stack example")
    parser.add_argument("folder", nargs="?", default=None, help="where to write it (default: a new temporary folder)")
    parser.add_argument(
        "--run",
        nargs=argparse.REMAINDER,
        default=None,
        metavar="OPTIONS",
        help="then run mbd supervise MODEL --launch with these options",
    )
    args = parser.parse_args(argv)
    folder = Path(args.folder) if args.folder else Path(tempfile.mkdtemp(prefix="mbd-web-stack-"))
    model = prepare(folder)
    command = [sys.executable, "-m", "mbd", "supervise", str(model), "--launch"]
    if args.run is None:
        print(model)
        print(f"supervise it with: mbd supervise {model} --launch", file=sys.stderr)
        return 0
    os.execv(sys.executable, [*command, *args.run])
    return 0  # pragma: no cover - execv does not return


if __name__ == "__main__":
    sys.exit(main())
