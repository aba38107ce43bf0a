"""The long fuzzing run: many bad inputs per reader, with counts of what each reader did.

    pytest bench/test_fuzz_bench.py --benchmark-disable -s     # MBD_FUZZ_CASES=2000 for more

Every reader of mbd gets ``MBD_FUZZ_CASES`` (default 500) mutated inputs (seeded,
reproducible: ``MBD_FUZZ_SEED``) and every hostile path; a crash is anything but a
read or one MbdError naming the file.  A sample also goes through the command line
(``MBD_FUZZ_CLI``, default 20 per reader).  Zenoh requests are fuzzed through
:func:`mbd.rpc.parse_request`, the check every request passes before any handler.
The table printed at the end is what docs/reliability.md quotes.
"""

from __future__ import annotations

import collections
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mbd.rpc import BadRequest, parse_request  # noqa: E402
from tests.fuzz.inputs import CORPUS, HOSTILE_PATHS, READERS, hostile_path, mutate, run_reader, write_case  # noqa: E402

CASES = int(os.environ.get("MBD_FUZZ_CASES", "500"))
CLI_CASES = int(os.environ.get("MBD_FUZZ_CLI", "20"))
SEED = int(os.environ.get("MBD_FUZZ_SEED", "14"))
MODELS = ROOT / "sam_models"
CLI = {
    "model": ["validate", "{}"],
    "include": ["validate", "{}"],
    "bench": ["validate", "{}"],
    "dxc-catalog": ["validate", "{}"],
    "observations": ["diagnose", str(MODELS / "robot.xml"), "{}"],
    "history": ["repair-plan", str(MODELS / "robot.xml"), str(MODELS / "obs" / "can_deadlock.json"), "--history", "{}"],
}
REQUESTS = [
    b"{}",
    b'{"component": "MO"}',
    b'{"kind": "spawn", "count": 2}',
    b'{"stop": ["BE", "MO"], "start": ["MO", "BE"], "timeout": 10}',
    b'{"kind": "blocked", "target": "env", "on": true}',
    b'{"vx": 0.5, "vy": 0.0, "omega": 0.1}',
]


def _limits() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


def test_fuzz_every_reader() -> None:
    rng = random.Random(SEED)
    table: dict[str, collections.Counter[str]] = {}
    crashes: list[str] = []
    slowest: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for reader in sorted(READERS):
            counts = table.setdefault(reader, collections.Counter())
            for number in range(CASES):
                good = rng.choice(CORPUS[reader])
                bad, how = mutate(good[1], rng)
                folder = Path(tmp) / f"{reader}-{number}"
                folder.mkdir()
                path, written = write_case(folder, reader, bad)
                outcome = run_reader(reader, path, written)
                counts[outcome.kind] += 1
                if outcome.kind == "error" and not outcome.has_line:
                    counts["error without line"] += 1
                slowest[reader] = max(slowest.get(reader, 0.0), outcome.seconds)
                if outcome.kind == "crash":
                    crashes.append(f"{reader} {how}: {outcome.message}")
            for kind in HOSTILE_PATHS:
                folder = Path(tmp) / f"{reader}-path-{kind}"
                folder.mkdir()
                outcome = run_reader(
                    "model" if reader == "include" else reader, hostile_path(folder, kind, READERS[reader][0])
                )
                counts[outcome.kind] += 1
                if outcome.kind == "crash":
                    crashes.append(f"{reader} path {kind}: {outcome.message}")
            if reader in CLI:
                for number in range(CLI_CASES):
                    good = rng.choice(CORPUS[reader])
                    bad, how = mutate(good[1], rng)
                    folder = Path(tmp) / f"{reader}-cli-{number}"
                    folder.mkdir()
                    path, written = write_case(folder, reader, bad)
                    argv = [a.replace("{}", str(path)) for a in CLI[reader]]
                    done = subprocess.run(
                        [sys.executable, "-m", "mbd", *argv],
                        capture_output=True,
                        text=True,
                        timeout=120,
                        preexec_fn=_limits,
                    )
                    counts["cli"] += 1
                    lines = done.stderr.strip().splitlines()
                    bad_exit = (
                        done.returncode not in (0, 1, 2, 3)
                        or "Traceback" in done.stderr
                        or (done.returncode == 2 and (len(lines) != 1 or not lines[0].startswith(str(folder))))
                    )
                    if bad_exit:
                        crashes.append(f"{reader} cli {how}: exit {done.returncode}: {done.stderr[-300:]}")
                        counts["cli crash"] += 1
        counts = table.setdefault("zenoh request", collections.Counter())
        for _ in range(CASES):
            bad, how = mutate(rng.choice(REQUESTS), rng)
            started = time.perf_counter()
            try:
                parse_request(bad)
                counts["ok"] += 1
            except BadRequest:
                counts["error"] += 1
            except Exception as error:  # noqa: BLE001
                counts["crash"] += 1
                crashes.append(f"request {how}: {type(error).__name__}: {error}")
            slowest["zenoh request"] = max(slowest.get("zenoh request", 0.0), time.perf_counter() - started)
    print(
        f"\nfuzzing, seed {SEED}, {CASES} mutated inputs per reader, {len(HOSTILE_PATHS)} hostile paths, "
        f"{CLI_CASES} through the command line"
    )
    print(
        f"{'reader':16s} {'inputs':>7s} {'read':>6s} {'refused':>8s} {'no line':>8s} {'crashes':>8s} {'cli':>5s} {'slowest s':>10s}"
    )
    for reader, counts in table.items():
        tried = counts["ok"] + counts["error"] + counts["crash"]
        print(
            f"{reader:16s} {tried:7d} {counts['ok']:6d} {counts['error']:8d} {counts['error without line']:8d} "
            f"{counts['crash'] + counts['cli crash']:8d} {counts['cli']:5d} {slowest.get(reader, 0.0):10.3f}"
        )
    for crash in crashes[:20]:
        print("CRASH", crash[:400])
    assert not crashes
