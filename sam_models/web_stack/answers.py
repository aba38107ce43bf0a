"""Exit 0 when a program of the web stack answers, 1 when not (the ``<launch>`` readiness check).

python answers.py http://127.0.0.1:PORT/PATH     a 200 answer within a second
python answers.py redis 127.0.0.1:PORT           +PONG to a PING within a second
"""

from __future__ import annotations

import socket
import sys
import urllib.request


def answers(argv: list[str]) -> bool:
    try:
        if argv[0] == "redis":
            host, _, port = argv[1].rpartition(":")
            with socket.create_connection((host, int(port)), timeout=1.0) as link:
                link.sendall(b"PING\r\n")
                return link.recv(64).startswith(b"+PONG")
        with urllib.request.urlopen(argv[0], timeout=1.0) as answer:
            return bool(answer.status == 200)
    except (OSError, ValueError, IndexError):
        return False


if __name__ == "__main__":
    sys.exit(0 if answers(sys.argv[1:]) else 1)
