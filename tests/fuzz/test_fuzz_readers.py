"""Fuzzed input to every reader: each case is read or refused with one MbdError naming the file.

Hypothesis draws a good file of the reader's corpus and one to three mutations
(:mod:`fuzz.inputs`); the examples are bounded so each reader takes a few seconds.
The longer run is ``bench/test_fuzz_bench.py``.
"""

from __future__ import annotations

import random
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.budget import examples

from .inputs import CORPUS, HOSTILE_PATHS, READERS, hostile_path, mutate, run_reader, write_case

EXAMPLES = 60


@pytest.mark.parametrize("reader", sorted(READERS))
def test_a_fuzzed_input_is_read_or_refused_with_one_line_naming_the_file(reader: str) -> None:
    @settings(
        max_examples=examples(EXAMPLES),
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(st.sampled_from(CORPUS[reader]), st.randoms(use_true_random=False))
    def case(good: tuple[str, bytes], rng: random.Random) -> None:
        bad, how = mutate(good[1], rng)
        with tempfile.TemporaryDirectory() as folder:
            path, written = write_case(Path(folder), reader, bad)
            outcome = run_reader(reader, path, written)
        assert outcome.kind != "crash", (how, outcome.message)
        assert outcome.seconds < 10.0, (how, outcome.seconds)

    case()


@pytest.mark.parametrize("kind", HOSTILE_PATHS)
@pytest.mark.parametrize("reader", sorted(set(READERS) - {"include"}))
def test_what_is_not_a_regular_file_is_refused_without_blocking(tmp_path: Path, reader: str, kind: str) -> None:
    path = hostile_path(tmp_path, kind, READERS[reader][0])
    outcome = run_reader(reader, path)
    assert outcome.kind != "crash", outcome.message
    if kind in ("folder", "fifo", "dev-zero", "symlink-loop") or (kind == "missing" and reader != "history"):
        assert outcome.kind == "error", outcome
    assert outcome.seconds < 5.0


def test_an_include_that_is_a_fifo_or_a_device_is_refused(tmp_path: Path) -> None:
    for kind in ("fifo", "dev-zero", "folder", "symlink-loop"):
        folder = tmp_path / kind
        folder.mkdir()
        hostile_path(folder, kind, ".xml")
        main = folder / "main.xml"
        main.write_text(f'<model name="m">\n  <include href="{kind}.xml"/>\n</model>\n')
        outcome = run_reader("model", main)
        assert outcome.kind == "error" and outcome.has_line, outcome
        assert ":2:" in outcome.message, outcome


CLI = {
    "model": ("validate", "{}"),
    "include": ("validate", "{}"),
    "bench": ("validate", "{}"),
    "dxc-catalog": ("validate", "{}"),
    "observations": ("diagnose", str(Path(__file__).resolve().parents[2] / "sam_models" / "robot.xml"), "{}"),
    "history": (
        "repair-plan",
        str(Path(__file__).resolve().parents[2] / "sam_models" / "robot.xml"),
        str(Path(__file__).resolve().parents[2] / "sam_models" / "obs" / "can_deadlock.json"),
        "--history",
        "{}",
    ),
}


def _limits() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


@pytest.mark.live
@pytest.mark.parametrize("reader", sorted(CLI))
def test_the_command_line_answers_a_sample_of_fuzzed_inputs_with_one_line_and_exit_2(
    tmp_path: Path, reader: str
) -> None:
    rng = random.Random(f"cli-{reader}")
    for number in range(4):
        good = rng.choice(CORPUS[reader])
        bad, how = mutate(good[1], rng)
        folder = tmp_path / str(number)
        folder.mkdir()
        path, written = write_case(folder, reader, bad)
        argv = [a.replace("{}", str(path)) for a in CLI[reader]]
        done = subprocess.run(
            [sys.executable, "-m", "mbd", *argv], capture_output=True, text=True, timeout=60, preexec_fn=_limits
        )
        assert done.returncode in (0, 1, 2, 3), (how, done.returncode, done.stderr[-500:])
        assert "Traceback" not in done.stderr
        if done.returncode == 2:
            lines = done.stderr.strip().splitlines()
            assert len(lines) == 1 and done.stdout == "", (how, done.stderr[-500:])
            assert lines[0].startswith((str(path), str(written), str(folder))), (how, lines[0][:300])
