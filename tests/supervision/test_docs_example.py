"""The Python example of docs/supervisor.md runs as written (a shorter duration, files in a tmp dir)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.supervision import EventKind, read_events

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(120)
def test_the_docs_example_attaches_to_a_custom_stack(tmp_path: Path) -> None:
    text = (ROOT / "docs" / "supervisor.md").read_text(encoding="utf-8")
    code = re.search(r"## From Python\n\n```python\n(.*?)```", text, re.S)
    assert code is not None
    lines = code.group(1).splitlines()
    assert 15 <= len(lines) <= 25  # about twenty lines
    program = code.group(1).replace("duration=20.0", "duration=4.0")
    program = program.replace('"sam_models/', f'"{ROOT}/sam_models/')
    program = program.replace('"events.jsonl"', f'"{tmp_path}/events.jsonl"').replace(
        '"history.json"', f'"{tmp_path}/history.json"'
    )
    done = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, timeout=100, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    kinds = [e.KIND for e in read_events(tmp_path / "events.jsonl")]
    assert kinds[0] is EventKind.STARTED and kinds[-1] is EventKind.STOPPED
    assert EventKind.DIAGNOSIS not in kinds  # a healthy stack: nothing to diagnose
    assert "started" in done.stdout
