"""Ceilings on what makes the code hard to read or to check: long functions, ``Any`` and
``type: ignore``.  A ceiling may be lowered whenever the code gets better; raising one is a
decision, said in the commit.

Counted over the three packages (``mbd``, ``observers``, ``robot``):

- a function's length is its lines from ``def`` to its last line, docstring included;
- ``Any`` is every use of the name in code (annotations, casts), imports not counted;
- ``type: ignore`` is every comment that holds it.
"""

from __future__ import annotations

import ast
import functools
import io
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mbd", "observers", "robot")

#: The longest a function may be (lines).
MAX_FUNCTION_LINES = 80
#: Functions allowed beyond it, each with its own ceiling and why it is one piece.
LONG_FUNCTIONS = {
    # the daemon's wiring: every collaborator of the loop built, started and closed in order
    # in one try/finally; its parts are the collaborators' constructors
    "mbd/supervision/loop.py:run_supervisor": 147,
    # within 80 lines as written, past them once `ruff format` put one argument or one rule
    # on a line: the next to split
    "observers/discover/writer.py:model_text": 101,
    "mbd/explain.py:_value_chain": 96,
    "mbd/security/pki.py:init_security": 96,
    "robot/campaign/report.py:build_report": 90,
    "mbd/repair/planner.py:plan_repair": 88,
    "mbd/security/zenoh_config.py:_shared_rules": 87,  # one table of rules
    "mbd/cli/supervise.py:run": 82,
}
#: Uses of ``Any`` (452 before the observers' samples and the commands' parsers were typed).
MAX_ANY = 423
#: ``type: ignore`` comments (49 before zenoh's unannotated calls were excluded once in
#: pyproject.toml and the commands' parsers typed).
MAX_TYPE_IGNORES = 17


def _sources() -> list[Path]:
    return sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


@functools.cache
def _parsed() -> tuple[tuple[Path, str, ast.Module], ...]:
    """Every module once: its path, text and tree."""
    found = []
    for path in _sources():
        text = path.read_text()
        found.append((path, text, ast.parse(text, str(path))))
    return tuple(found)


def function_lengths() -> dict[str, int]:
    """Every function's length, by ``path:name`` (the longest of the same name in one file)."""
    found: dict[str, int] = {}
    for path, _, tree in _parsed():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno is not None:
                where = f"{path.relative_to(ROOT)}:{node.name}"
                found[where] = max(found.get(where, 0), node.end_lineno - node.lineno + 1)
    return found


def any_in(source: str | ast.Module) -> int:
    """Uses of ``Any`` in one module's code (``Any`` and ``typing.Any``; imports not counted)."""
    total = 0
    for node in ast.walk(ast.parse(source) if isinstance(source, str) else source):
        if isinstance(node, ast.Name) and node.id == "Any":
            total += 1
        elif (
            isinstance(node, ast.Attribute)
            and node.attr == "Any"
            and isinstance(node.value, ast.Name)
            and node.value.id == "typing"
        ):
            total += 1
    return total


def type_ignores_in(source: str) -> int:
    """Comments holding ``type: ignore`` in one module (a string that says it is no comment)."""
    return sum(
        1
        for token in tokenize.generate_tokens(io.StringIO(source).readline)
        if token.type == tokenize.COMMENT and "type: ignore" in token.string
    )


def count_any() -> int:
    return sum(any_in(tree) for _, _, tree in _parsed())


def count_type_ignores() -> int:
    return sum(type_ignores_in(text) for _, text, _ in _parsed())


def test_no_function_is_longer_than_the_ceiling() -> None:
    lengths = function_lengths()
    too_long = {where: n for where, n in lengths.items() if n > LONG_FUNCTIONS.get(where, MAX_FUNCTION_LINES)}
    assert too_long == {}, f"split these where a step has a name (at most {MAX_FUNCTION_LINES} lines)"


def test_every_long_function_allowed_is_still_there_and_still_long() -> None:
    lengths = function_lengths()
    stale = [where for where in LONG_FUNCTIONS if lengths.get(where, 0) <= MAX_FUNCTION_LINES]
    assert stale == [], "drop these from LONG_FUNCTIONS: they fit the ceiling now"


def test_any_is_used_no_more_than_the_ceiling() -> None:
    assert count_any() <= MAX_ANY


def test_type_ignores_are_no_more_than_the_ceiling() -> None:
    assert count_type_ignores() <= MAX_TYPE_IGNORES


def test_the_census_counts_uses_not_imports_and_comments_not_strings() -> None:
    source = (
        "from typing import Any\nimport typing\n"
        "x: Any = 1\ny: typing.Any = 2\n"
        "z = 3  # type: ignore[misc]\n"
        "w = 'a string saying # type: ignore and Any'\n"
    )
    assert (any_in(source), type_ignores_in(source)) == (2, 1)
