"""A Zenoh router as rmw_zenoh's ``rmw_zenohd`` runs one: no authentication,
multicast scouting off, listening on one endpoint (default ``tcp/127.0.0.1:7447``).

    python examples/ros2/nodes/router.py [--listen tcp/127.0.0.1:7447]

Prints ``ready <endpoint>`` once it listens, then runs until SIGTERM or SIGINT.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading

import zenoh


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--listen", default="tcp/127.0.0.1:7447")
    args = parser.parse_args()
    config = zenoh.Config()
    config.insert_json5("mode", '"router"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps([args.listen]))
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    session = zenoh.open(config)
    print(f"ready {args.listen}", flush=True)
    stop.wait()
    session.close()  # type: ignore[no-untyped-call]
    return 0


if __name__ == "__main__":
    sys.exit(main())
