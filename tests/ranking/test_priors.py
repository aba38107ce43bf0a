"""Priors by attribute, type and kind; the independence of faults."""

from __future__ import annotations

from pathlib import Path

import pytest

import mbd
from mbd.models.reader import load_model
from mbd.ranking.priors import GATE_PRIOR, SOFTWARE_PRIOR, TYPED_PRIOR, prior_of_set, priors_of

ROOT = Path(__file__).resolve().parents[2]


def test_the_msl_robot_takes_software_defaults_and_the_hardware_library_priors() -> None:
    priors = priors_of(load_model(ROOT / "sam_models" / "msl.xml"))
    assert priors["MO"] == SOFTWARE_PRIOR
    assert (priors["m"], priors["w"], priors["v"], priors["l"], priors["env"]) == (0.002, 0.005, 0.005, 0.003, 0.02)


def test_a_component_attribute_beats_its_type_and_a_user_type_may_declare_one(tmp_path: Path) -> None:
    path = tmp_path / "m.xml"
    path.write_text(
        '<model name="m"><include library="hardware"/>'
        '<type name="pump" prior="0.07"><rule>on(self) implies flow</rule></type>'
        '<type name="valve"><rule>open(self) implies flow</rule></type>'
        '<component name="p" type="pump"/><component name="q" type="valve"/>'
        '<component name="m" type="motor" prior="0.3"/>'
        '<component name="S" processes="1" prior="0.25"/>'
        '<component name="g" type="and" inputs="x y" output="z"/></model>'
    )
    priors = priors_of(load_model(path))
    assert priors == {"p": 0.07, "q": TYPED_PRIOR, "m": 0.3, "S": 0.25, "g": GATE_PRIOR}


def test_a_circuit_gets_the_gate_prior(tmp_path: Path) -> None:
    bench = tmp_path / "c.bench"
    bench.write_text("INPUT(1)\nINPUT(2)\nOUTPUT(4)\n3 = NAND(1, 2)\n4 = NOT(3)\n")
    diagnoser = mbd.Diagnoser(load_model(bench))
    assert set(diagnoser.priors.values()) == {GATE_PRIOR}


def test_a_fault_set_prior_multiplies_independent_faults() -> None:
    priors = {"a": 0.1, "b": 0.2, "c": 0.3}
    assert prior_of_set({"a", "c"}, priors) == pytest.approx(0.1 * 0.8 * 0.3)
    assert prior_of_set(set(), priors) == pytest.approx(0.9 * 0.8 * 0.7)
