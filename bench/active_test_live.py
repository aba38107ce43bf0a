"""The active test on the live robot: how often a laser sweep turns ``{env}`` or ``{v}`` into the
right single diagnosis, and what it costs.

Usage (from the repository root)::

    python bench/active_test_live.py [--rounds 5]

Starts the simulated robot stack (mbd.robot.launcher.stack, every service its own process, Zenoh on a
free loopback endpoint) and, each round: waits until the robot drives, blocks it (``blocked env``),
waits for the Section 7.3 picture (drive command and wheels on, no movement seen), hands that
picture without the laser's reading to a supervisor whose model declares the ``look`` test
(``robot/laser/sweep``), and records the diagnoses before and after the test, the test's time and
the time from the injection to the single diagnosis; then clears the fault. Prints one line per
round and a summary with the load average.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mbd.models.reader import load_model  # noqa: E402
from mbd.observers.session import free_endpoint, open_session  # noqa: E402
from mbd.robot.faults import inject  # noqa: E402
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack  # noqa: E402
from mbd.supervision import EventKind  # noqa: E402
from mbd.supervision.active_tests import ZenohTester  # noqa: E402
from mbd.supervision.supervisor import Supervisor  # noqa: E402
from tests.robot.robot_watch import Watch  # noqa: E402

LOOK = (
    '<test name="look" kind="query" key="robot/laser/sweep" reveals="obs_obstacle(l)" max-s="2" allowed="phase:idle"/>'
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="active-test-"))
    source = Path(DEFAULT_MODEL)
    for item in source.parent.iterdir():
        if item.suffix == ".xml":
            shutil.copy(item, folder / item.name)
    (folder / "with_test.xml").write_text(
        f'<model name="msl-test" format="1"><include href="{source.name}"/>{LOOK}</model>'
    )
    model = load_model(folder / "with_test.xml")
    software = frozenset(n for n, c in model.components.items() if c.type is None)
    stack = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=folder / "logs")
    stack.start()
    right = 0
    costs: list[float] = []
    totals: list[float] = []
    try:
        with Watch(load_model(DEFAULT_MODEL), stack.endpoint) as watch:
            session = open_session(connect=[stack.endpoint], role="supervisor")
            try:
                for k in range(args.rounds):
                    watch.wait_for(
                        lambda v: v.get("drive_command(m)") is True and v.get("obs_move(v)") is True, timeout=30.0
                    )
                    injected = time.monotonic()
                    inject("blocked", "env", endpoint=stack.endpoint)
                    values = watch.wait_for(
                        lambda v: (
                            v.get("drive_command(m)") is True
                            and v.get("obs_wheels(w)") is True
                            and v.get("obs_move(v)") is False
                        ),
                        timeout=15.0,
                    )
                    picture = {a: v for a, v in values.items() if v is not None and a != "obs_obstacle(l)"}
                    sup = Supervisor(model, managed=software, stable=0.5, settle_for=1.0, tester=ZenohTester(session))
                    sup.update(picture, 0.0)
                    sup.update({}, 1.0)
                    total = time.monotonic() - injected
                    before = next((e.diagnoses for e in sup.events if e.KIND is EventKind.TEST_STARTED), None)
                    done = next((e for e in sup.events if e.KIND is EventKind.TEST), None)
                    after = next((e.diagnoses for e in sup.events if e.KIND is EventKind.DIAGNOSIS), None)
                    ok = after is not None and [list(d) for d in after] == [["env"]]
                    right += ok
                    if done is not None:
                        costs.append(done.seconds)  # type: ignore[attr-defined]
                    totals.append(total)
                    print(
                        f"round {k + 1}: before {before} test {getattr(done, 'outcome', None)} "
                        f"{getattr(done, 'seconds', 0) * 1000:.1f} ms, after {after}, "
                        f"injection to diagnosis {total:.2f} s"
                    )
                    inject("blocked", "env", endpoint=stack.endpoint, on=False)
            finally:
                session.close()  # type: ignore[no-untyped-call]
    finally:
        stack.stop()
        shutil.rmtree(folder, ignore_errors=True)
    print(
        f"right single diagnosis {right}/{args.rounds}; test median "
        f"{statistics.median(costs) * 1000 if costs else float('nan'):.1f} ms; injection to diagnosis median "
        f"{statistics.median(totals):.2f} s; load average {os.getloadavg()[0]:.2f}"
    )
    return 0 if right == args.rounds else 1


if __name__ == "__main__":
    sys.exit(main())
