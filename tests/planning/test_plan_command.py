"""``mbd plan``: the plan and kernels as JSON and text; bad PDDL exits 2 with one line; no plan exits 3."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.cli.main import main

from .delivery_world import DOMAIN, PROBLEM

DOMAIN_TEXT = Path(DOMAIN).read_text()
PROBLEM_TEXT = Path(PROBLEM).read_text()


def test_json_is_the_plan_and_the_kernels_k1_to_k5(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", DOMAIN, PROBLEM, "--kernels", "--format", "json"]) == 0
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert set(data) == {"plan", "kernels"} and err == ""
    assert data["plan"] == [
        "move(room_c, room_a)",
        "pickup(room_a, letter)",
        "move(room_a, room_d)",
        "release(room_d, letter)",
    ]
    assert len(data["kernels"]) == 5
    assert data["kernels"][0][:2] == ["accessible(room_d)", "not at(room_d)"]
    assert data["kernels"][-1] == ["isat(letter,room_d)"]


def test_json_without_kernels_is_the_plan_alone(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", DOMAIN, PROBLEM, "--format", "json"]) == 0
    assert set(json.loads(capsys.readouterr().out)) == {"plan"}


def test_text_numbers_the_steps_between_their_kernels(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", DOMAIN, PROBLEM, "--kernels"]) == 0
    out = capsys.readouterr().out
    assert "  1. move(room_c, room_a)" in out and "K5: isat(letter,room_d)" in out


EXAMPLES = Path(DOMAIN).parent


@pytest.mark.parametrize("name", sorted(p.name[: -len("-problem.pddl")] for p in EXAMPLES.glob("*-problem.pddl")))
def test_every_shipped_example_problem_has_a_plan(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    domain, problem = EXAMPLES / f"{name}-domain.pddl", EXAMPLES / f"{name}-problem.pddl"
    assert main(["plan", str(domain), str(problem)]) == 0, capsys.readouterr().err
    assert "a plan of" in capsys.readouterr().out


@pytest.mark.live
def test_the_command_is_an_entry_point_of_the_installed_mbd() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "mbd", "plan", DOMAIN, PROBLEM, "--format", "json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["plan"][0] == "move(room_c, room_a)"


BAD_PROBLEMS = {
    "unknown object": (
        PROBLEM_TEXT.replace("(:goal (isat letter room_d))", "(:goal (isat letter room_x))"),
        "room_x",
        "(:goal",
    ),
    "unknown predicate": (PROBLEM_TEXT.replace("(at room_c)", "(att room_c)"), "att", "(att room_c)"),
    "wrong arity": (PROBLEM_TEXT.replace("(at room_c)", "(at room_c room_a)"), "arguments", "(at room_c room_a)"),
    "wrong type": (PROBLEM_TEXT.replace("(at room_c)", "(at letter)"), "type", "(at letter)"),
    "syntax": (PROBLEM_TEXT.replace("(:init", "(:init ((", 1), "parse", "(:init (("),
    "other domain": (
        PROBLEM_TEXT.replace("(:domain delivery)", "(:domain logistics)"),
        "logistics",
        "(:domain logistics)",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_PROBLEMS))
def test_a_bad_problem_is_one_line_naming_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    text, word, line_text = BAD_PROBLEMS[case]
    path = tmp_path / "problem.pddl"
    path.write_text(text)
    assert main(["plan", DOMAIN, str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    expected_line = next(n for n, line in enumerate(text.splitlines(), 1) if line_text in line)
    assert err.startswith(f"{path}:{expected_line}:"), err
    assert word in err


BAD_DOMAINS = {
    "unknown predicate in an effect": (
        DOMAIN_TEXT.replace(":effect (hold ?item))", ":effect (holds ?item))"),
        "holds",
        ":effect (holds ?item))",
    ),
    "unknown variable": (
        DOMAIN_TEXT.replace("(at ?origin) (not (at ?dest))", "(at ?from) (not (at ?dest))"),
        "?from",
        "(at ?from)",
    ),
    "unsupported disjunction": (
        DOMAIN_TEXT.replace("(and (at ?position) (hold ?item))", "(or (at ?position) (hold ?item))"),
        "disjunctive",
        "(or (at ?position)",
    ),
    "unsupported requirement": (
        DOMAIN_TEXT.replace(":universal-preconditions", ":universal-preconditions :fluents"),
        "not supported",
        ":requirements",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_DOMAINS))
def test_a_bad_domain_is_one_line_naming_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    text, word, line_text = BAD_DOMAINS[case]
    assert text != DOMAIN_TEXT
    path = tmp_path / "domain.pddl"
    path.write_text(text)
    assert main(["plan", str(path), PROBLEM]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    expected_line = next(n for n, line in enumerate(text.splitlines(), 1) if line_text in line)
    assert err.startswith(f"{path}:{expected_line}"), err
    assert word in err


def test_a_missing_file_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", DOMAIN, str(tmp_path / "nope.pddl")]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "nope.pddl") in err and len(err.strip().splitlines()) == 1


def test_no_plan_is_exit_3_naming_the_problem(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "closed.pddl"
    path.write_text(PROBLEM_TEXT.replace("(accessible room_d)", ""))
    assert main(["plan", DOMAIN, str(path), "--format", "json"]) == 3
    out, err = capsys.readouterr()
    assert out == "" and str(path) in err and "no plan" in err and len(err.strip().splitlines()) == 1
