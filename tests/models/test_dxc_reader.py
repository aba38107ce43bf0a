"""DXC system catalogs and .scn scenarios: nets, gates, ground truth, and bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mbd.errors import ModelError, ObservationError
from mbd.models.bench import read_bench
from mbd.models.dxc import check_sensors, read_ground_truth, read_scenario, read_scenario_file, read_system

from ..circuits.helpers import netlist_file, system_file

HEADER = (
    '<?xml version="1.0"?>\n<systemCatalog xmlns="urn:org:dx-competition:system">\n'
    "<systems><system><systemName>t</systemName><components>\n"
)


def catalog(components: str, connections: str) -> str:
    return (
        HEADER
        + components
        + "</components><connections>\n"
        + connections
        + "</connections></system></systems></systemCatalog>\n"
    )


def comp(name: str, kind: str) -> str:
    return f"<component><name>{name}</name><componentType>{kind}</componentType></component>\n"


def conn(a: str, b: str) -> str:
    return f"<connection><c1>{a}</c1><c2>{b}</c2></connection>\n"


INVERTER = (
    comp("i1", "port") + comp("o1", "port") + comp("g1", "inverter") + comp("g1.o", "wire") + comp("g1.i1", "wire")
)


def write(tmp_path: Path, text: str, name: str = "sys.xml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_a_catalog_gate_reads_its_wires_as_nets_named_after_ports(tmp_path: Path) -> None:
    model = read_system(write(tmp_path, catalog(INVERTER, conn("g1.o", "o1") + conn("g1.i1", "i1"))))
    assert model.format == "dxc"
    assert model.components["g1"].type == "not"
    assert model.components["g1"].ports == {"inputs": "i1", "output": "o1"}
    assert model.inputs == ("i1",) and model.outputs == ("o1",)


def test_a_catalog_with_a_doctype_is_rejected(tmp_path: Path) -> None:
    text = catalog(INVERTER, conn("g1.o", "o1") + conn("g1.i1", "i1"))
    text = text.replace('<?xml version="1.0"?>\n', '<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY e "boom">]>\n')
    with pytest.raises(ModelError, match="DOCTYPE"):
        read_system(write(tmp_path, text))


@pytest.mark.parametrize(
    ("components", "connections", "words"),
    [
        (INVERTER.replace("inverter", "mux2"), conn("g1.o", "o1") + conn("g1.i1", "i1"), "unknown gate type 'mux2'"),
        (
            INVERTER + comp("g2", "buffer") + comp("g2.o", "wire") + comp("g2.i1", "wire"),
            conn("g1.o", "o1") + conn("g1.i1", "i1") + conn("g2.o", "o1") + conn("g2.i1", "i1"),
            "driven by two gates",
        ),
        (INVERTER + comp("z1", "probe"), conn("g1.o", "o1") + conn("g1.i1", "z1"), "driven by nothing"),
        (INVERTER, conn("g1.o", "o1") + conn("g1.i1", "nowhere"), "names nothing in the system"),
    ],
)
def test_bad_catalog_is_a_model_error_naming_file_and_line(
    tmp_path: Path, components: str, connections: str, words: str
) -> None:
    path = write(tmp_path, catalog(components, connections))
    with pytest.raises(ModelError) as caught:
        read_system(path)
    assert caught.value.line is not None and str(caught.value).startswith(f"{path}:{caught.value.line}: ")
    assert words in str(caught.value)


def test_an_unconnected_port_is_an_atom_that_constrains_nothing(tmp_path: Path) -> None:
    from mbd.circuits.netlist import compile_circuit
    from mbd.search.maxsat import MaxSatEngine

    text = catalog(INVERTER + comp("o2", "port"), conn("g1.o", "o1") + conn("g1.i1", "i1"))
    model = read_system(write(tmp_path, text))
    assert "o2" in model.outputs
    engine = MaxSatEngine(compile_circuit(model))
    for value in (True, False):
        assert engine.diagnose({"i1": True, "o1": False, "o2": value}).diagnoses == [frozenset()]


SCN = """sensors @0 { i1 = true, o1 = false };
faultInjection @5000 isInjection = true, fault = { g1 = faulty }, parameters = {};
sensors @6000 { i1 = true, o1 = true };
ambiguityGroup @7000 size = 1, minCardinality = 1, diagnoses = { { g1 } };

normalizationFactor = 1.0000000000;
"""


def test_the_last_sensors_line_of_a_scenario_is_the_observation(tmp_path: Path) -> None:
    path = write(tmp_path, SCN, "a.scn")
    assert read_scenario(path) == {"i1": True, "o1": True}
    scenario = read_scenario_file(path)
    assert scenario.faults == ["g1"]
    truth = read_ground_truth(path)
    assert truth is not None and not truth.timeout and truth.diagnoses == (frozenset({"g1"}),)
    assert truth.min_cardinality == 1


def test_a_timeout_ground_truth_is_reported_as_such(tmp_path: Path) -> None:
    text = SCN.replace(
        "size = 1, minCardinality = 1, diagnoses = { { g1 } }",
        "size = -1, minCardinality = -1, diagnoses = { TIMEOUT }",
    )
    truth = read_ground_truth(write(tmp_path, text, "t.scn"))
    assert truth is not None and truth.timeout


@pytest.mark.parametrize(
    ("bad", "line"),
    [
        ("sensors @6000 { i1 = true, o1 = maybe };", 3),
        ("sensors @6000 { i1 = true, o1 = true }", 3),
        ("bogus line;", 3),
    ],
)
def test_a_malformed_scenario_line_is_an_observation_error_naming_the_line(tmp_path: Path, bad: str, line: int) -> None:
    text = SCN.replace("sensors @6000 { i1 = true, o1 = true };", bad)
    path = write(tmp_path, text, "m.scn")
    with pytest.raises(ObservationError) as caught:
        read_scenario(path)
    assert caught.value.line == line and str(caught.value).startswith(f"{path}:{line}: ")


def test_a_sensor_that_names_nothing_is_reported_with_its_line(tmp_path: Path) -> None:
    path = write(tmp_path, SCN.replace("o1 = true }", "o9 = true }"), "s.scn")
    with pytest.raises(ObservationError) as caught:
        check_sensors(read_scenario_file(path), {"i1", "o1"})
    assert caught.value.line == 3 and "'o9'" in str(caught.value)


@pytest.mark.live
def test_mbd_diagnose_exits_2_on_a_sensor_that_names_nothing(tmp_path: Path) -> None:
    system = write(tmp_path, catalog(INVERTER, conn("g1.o", "o1") + conn("g1.i1", "i1")))
    scn = write(tmp_path, SCN.replace("o1 = true }", "o9 = true }"), "s.scn")
    done = subprocess.run(
        [sys.executable, "-m", "mbd", "diagnose", system, scn], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and scn in lines[0] and "o9" in lines[0]


@pytest.mark.slow
def test_every_dxc_catalog_matches_its_iscas_netlist_gate_for_gate() -> None:
    """DXC gate gateX drives net GX/GXgat; sensor iK/oK is the K-th INPUT/OUTPUT line."""
    for name in ("c17", "c432", "c499", "c880", "c1355", "c1908", "c2670", "c3540", "c5315", "c6288", "c7552"):
        dxc = read_system(str(system_file(name)))
        bench = read_bench(str(netlist_file(name)))
        assert len(dxc.components) == len(bench.components), name

        def bench_gate(gate: str) -> str:
            number = gate[len("gate") :]
            for candidate in (f"G{number}gat", f"G{number}", number):
                if candidate in bench.components:
                    return candidate
            raise AssertionError(f"{name}: no bench gate for {gate}")

        driver = {c.gate_output: c.name for c in dxc.components.values()}

        def bench_net(net: str) -> str:
            if net in driver:
                return bench_gate(driver[net])
            assert net.startswith("i"), (name, net)
            return bench.inputs[int(net[1:]) - 1]

        for gate, component in dxc.components.items():
            twin = bench.components[bench_gate(gate)]
            assert twin.type == component.type, (name, gate)
            assert [bench_net(n) for n in component.gate_inputs] == list(twin.gate_inputs), (name, gate)
        for port in dxc.outputs:
            if port in driver:
                assert bench_gate(driver[port]) == bench.outputs[int(port[1:]) - 1], (name, port)
