"""A third-party Zenoh peer (run as a script, never imported): no mbd, no credentials.

    python plain_peer.py ENDPOINT KEY PERIOD_MS

Listens on ENDPOINT (multicast scouting off, as any deployment configured by hand)
and publishes a counter on KEY every PERIOD_MS milliseconds; prints ``ready`` once
its session is up and runs until killed or its stdin closes.
"""

from __future__ import annotations

import json
import sys
import threading
import time

import zenoh


def main(endpoint: str, key: str, period_ms: float) -> None:
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps([endpoint]))
    session = zenoh.open(config)
    publisher = session.declare_publisher(key)
    stop = threading.Event()

    def stop_at_end_of_input() -> None:
        sys.stdin.read()
        stop.set()

    threading.Thread(target=stop_at_end_of_input, daemon=True).start()
    print("ready", flush=True)
    count = 0
    next_at = time.monotonic()
    while not stop.is_set():
        publisher.put(str(count))
        count += 1
        next_at += period_ms / 1000.0
        stop.wait(max(0.0, next_at - time.monotonic()))
    session.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]))
