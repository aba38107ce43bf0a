"""The ISCAS .bench reader: gates, ports, and one-line errors naming file and line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mbd.errors import ModelError
from mbd.models.bench import parse_bench, read_bench

from ..circuits.helpers import netlist_file

C17 = """# c17
INPUT(G1gat)
INPUT(G2gat)
INPUT(G3gat)
INPUT(G6gat)
INPUT(G7gat)
OUTPUT(G22gat)
OUTPUT(G23gat)

G10gat = nand(G1gat, G3gat)
G11gat = NAND(G3gat, G6gat)
G16gat = nand(G2gat, G11gat)
G19gat = nand(G11gat, G7gat)
G22gat = nand(G10gat, G16gat)
G23gat = nand(G16gat, G19gat)
"""


def test_bench_gates_are_components_named_after_their_output_net() -> None:
    model = parse_bench(C17, "c17.bench")
    assert model.format == "bench"
    assert list(model.components)[:2] == ["G10gat", "G11gat"]
    gate = model.components["G16gat"]
    assert gate.type == "nand"
    assert gate.ports == {"inputs": "G2gat G11gat", "output": "G16gat"}
    assert gate.location is not None and gate.location.line == 12
    assert model.inputs == ("G1gat", "G2gat", "G3gat", "G6gat", "G7gat")
    assert model.outputs == ("G22gat", "G23gat")


def test_bench_keywords_in_any_case_and_buff_alias() -> None:
    model = parse_bench("input(a)\nOutput(c)\nb = BUFF(a)\nc = Not(b)  # inverter\n", "x.bench")
    assert [c.type for c in model.components.values()] == ["buf", "not"]


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("INPUT(a)\nOUTPUT(b)\nb = MUX(a, a)\n", 3, "unknown gate type 'MUX'"),
        ("INPUT(a)\nOUTPUT(b)\nb = not(a)\nb = buf(a)\n", 4, "driven by two gates"),
        ("INPUT(a)\nOUTPUT(a)\na = not(a)\n", 3, "driven by two gates"),
        ("INPUT(a)\nOUTPUT(b)\nb = and(a, z)\n", 3, "'z' of gate 'b' is driven by nothing"),
        ("INPUT(a)\nOUTPUT(b)\nb = and(a\n", 3, "malformed line"),
        ("INPUT(a)\nOUTPUT(b)\nb = not(a, a)\n", 3, "exactly one input"),
        ("INPUT(a)\nOUTPUT(q)\n", 2, "'q' is driven by nothing"),
    ],
)
def test_bad_netlist_line_is_a_model_error_naming_file_and_line(text: str, line: int, words: str) -> None:
    with pytest.raises(ModelError) as caught:
        parse_bench(text, "bad.bench")
    assert caught.value.line == line
    assert str(caught.value).startswith(f"bad.bench:{line}: ")
    assert words in str(caught.value)


def test_output_wired_straight_to_an_input_is_an_atom_that_constrains_nothing() -> None:
    model = parse_bench("INPUT(a)\nINPUT(b)\nOUTPUT(a)\nOUTPUT(c)\nc = not(b)\n", "w.bench")
    from mbd.circuits.netlist import compile_circuit

    theory = compile_circuit(model)
    assert "a" in theory.index
    assert model.outputs == ("a", "c")


@pytest.mark.live
def test_mbd_diagnose_exits_2_with_one_line_on_a_bad_bench_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bench"
    bad.write_text("INPUT(a)\nOUTPUT(b)\nb = frob(a)\n")
    obs = tmp_path / "obs.json"
    obs.write_text('{"observations": {"a": true}}')
    done = subprocess.run(
        [sys.executable, "-m", "mbd", "diagnose", str(bad), str(obs)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{bad}:3:" in lines[0] and "frob" in lines[0]
    assert done.stdout == ""


def test_every_iscas_netlist_reads_with_its_gate_count() -> None:
    counts = {
        "c17": 6,
        "c432": 160,
        "c499": 202,
        "c880": 383,
        "c1355": 546,
        "c1908": 880,
        "c2670": 1193,
        "c3540": 1669,
        "c5315": 2307,
        "c6288": 2416,
        "c7552": 3512,
    }
    for name, gates in counts.items():
        model = read_bench(str(netlist_file(name)))
        assert len(model.components) == gates, name
