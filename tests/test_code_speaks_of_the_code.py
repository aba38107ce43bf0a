"""Code and its docstrings speak of what the code is: no tracker numbers, no design-brief file names.

The format reference is ``docs/contracts.md``; references name it, not a file
outside the repository, and no comment points at a tracker entry.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("mbd", "observers", "robot", "sam_models", "tests", "bench")
FORBIDDEN = {
    "a design brief's file name (say docs/contracts.md)": re.compile("CONTRACTS" + r"\.md"),
    "a tracker entry": re.compile(r"\bissues?\s*#?\s*\d+", re.IGNORECASE),
    "people or the project's history": re.compile(r"\bthe lead\b|\blead's\b", re.IGNORECASE),
}


def _sources() -> list[Path]:
    return sorted(path for folder in FOLDERS for path in (ROOT / folder).rglob("*.py"))


def test_no_source_file_names_a_tracker_entry_a_brief_or_people() -> None:
    found = []
    for path in _sources():
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            for what, pattern in FORBIDDEN.items():
                if pattern.search(line):
                    found.append(f"{path.relative_to(ROOT)}:{number}: {what}: {line.strip()}")
    assert found == []


def test_every_package_docstring_says_what_the_package_holds() -> None:
    placeholders = [
        str(path.relative_to(ROOT))
        for path in _sources()
        if path.name == "__init__.py" and re.match(r'\s*"""\w+ subpackage\."""', path.read_text(encoding="utf-8"))
    ]
    assert placeholders == []
