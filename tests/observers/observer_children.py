"""Child processes for the observer integration tests (run as scripts, never imported).

    python observer_children.py publish ENDPOINT KEY HZ [listen]
    python observer_children.py token ENDPOINT KEY        (stdin: undeclare / declare)
    python observer_children.py service ENDPOINT KEY      (a queryable that traces calls)
    python observer_children.py flood ENDPOINT PREFIX N RATE  (RATE samples/s over PREFIX/0..N-1)

Each prints ``ready`` on stdout once its Zenoh session is up, then runs until killed
(or until its stdin closes).
"""

from __future__ import annotations

import json
import sys
import threading
import time

import zenoh

from mbd.observers.session import open_session, trace_key


def publish(endpoint: str, key: str, hz: float, listen: bool) -> None:
    session = open_session(listen=[endpoint]) if listen else open_session(connect=[endpoint])
    publisher = session.declare_publisher(key)
    print("ready", flush=True)
    period = 1.0 / hz
    next_at = time.monotonic()
    count = 0
    while True:
        publisher.put(f'{{"n": {count}, "speed": 0.5}}')
        count += 1
        next_at += period
        delay = next_at - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def token(endpoint: str, key: str) -> None:
    session = open_session(connect=[endpoint])
    alive: zenoh.LivelinessToken | None = session.liveliness().declare_token(key)
    print("ready", flush=True)
    for line in sys.stdin:
        command = line.strip()
        if command == "undeclare" and alive is not None:
            alive.undeclare()
            alive = None
        elif command == "declare" and alive is None:
            alive = session.liveliness().declare_token(key)
        print(command, flush=True)
    session.close()


def service(endpoint: str, key: str) -> None:
    session = open_session(connect=[endpoint])
    queryable = session.declare_queryable(key)  # a FIFO channel: handled in this loop
    print("ready", flush=True)
    threading.Thread(target=lambda: (sys.stdin.read(), session.close()), daemon=True).start()
    for query in queryable:
        query.reply(key, b"ok")
        session.put(trace_key(key), json.dumps({"caller": "test", "at": time.time()}))


def flood(endpoint: str, prefix: str, keys: int, rate: float) -> None:
    session = open_session(connect=[endpoint])
    publishers = [session.declare_publisher(f"{prefix}/{i}") for i in range(keys)]
    print("ready", flush=True)
    burst = max(1, int(rate / 100))  # a burst every 10 ms
    next_at = time.monotonic()
    sent = 0
    while True:
        for _ in range(burst):
            publishers[sent % keys].put(b'{"speed": 0.5}')
            sent += 1
        next_at += burst / rate
        delay = next_at - time.monotonic()
        if delay > 0:
            time.sleep(delay)


if __name__ == "__main__":
    mode, endpoint, key = sys.argv[1:4]
    if mode == "publish":
        publish(endpoint, key, float(sys.argv[4]), len(sys.argv) > 5 and sys.argv[5] == "listen")
    elif mode == "token":
        token(endpoint, key)
    elif mode == "service":
        service(endpoint, key)
    elif mode == "flood":
        flood(endpoint, key, int(sys.argv[4]), float(sys.argv[5]))
    else:
        raise SystemExit(f"unknown mode {mode!r}")
