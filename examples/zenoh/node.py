"""A plain Zenoh program, as a third party would write one: no mbd, no credentials.

    python node.py --connect tcp/127.0.0.1:7447 --name sensor --token demo/alive/sensor \
        --publish demo/sensor/scan@20 --publish demo/sensor/status@2

Declares the liveliness token while it runs and publishes a small JSON sample on each
``KEY@HZ`` at that rate until it is stopped (SIGTERM or SIGINT).  ``--router LISTEN``
makes it the system's router instead (listening on that endpoint, publishing too if
asked).  Multicast scouting is off: it only talks on the endpoints it is given.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time

import zenoh


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", default=None, help="endpoint to connect to")
    parser.add_argument("--router", default=None, metavar="LISTEN", help="be a router listening on LISTEN")
    parser.add_argument("--name", default="node")
    parser.add_argument("--token", default=None, help="liveliness token to declare")
    parser.add_argument("--publish", action="append", default=[], metavar="KEY@HZ")
    args = parser.parse_args()

    config = zenoh.Config()
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    if args.router:
        config.insert_json5("mode", '"router"')
        config.insert_json5("listen/endpoints", json.dumps([args.router]))
    else:
        config.insert_json5("mode", '"peer"')
        config.insert_json5("listen/endpoints", "[]")
    if args.connect:
        config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    session = zenoh.open(config)
    token = session.liveliness().declare_token(args.token) if args.token else None
    schedule = []
    for item in args.publish:
        key, _, hz = item.rpartition("@")
        schedule.append([session.declare_publisher(key), 1.0 / float(hz), time.monotonic(), 0])
    while not stop.is_set():
        now = time.monotonic()
        for entry in schedule:
            publisher, period, due, count = entry
            if now >= due:
                publisher.put(json.dumps({"from": args.name, "seq": count}))
                entry[2] = max(due + period, now - period)  # keep the rate, skip what a stall missed
                entry[3] = count + 1
        wait = min((e[2] for e in schedule), default=now + 0.5) - time.monotonic()
        stop.wait(max(0.0, min(wait, 0.5)))
    if token is not None:
        token.undeclare()
    session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
