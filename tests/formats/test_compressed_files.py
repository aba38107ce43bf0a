"""Every reader takes ``.gz`` and ``.xz`` files as if they were plain; a corrupt one is one line, exit 2."""

from __future__ import annotations

import gzip
import lzma
import shutil
from pathlib import Path
from typing import Callable

import pytest

import mbd
from mbd.cli.main import main
from mbd.models.dxc import read_scenario_file

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "sam_models"
SCENARIO = REPO / "benchmarks" / "dxc" / "scenarios" / "c432" / "c432.010.scn"
COMPRESS: dict[str, Callable[[bytes], bytes]] = {".gz": gzip.compress, ".xz": lzma.compress}


def _compressed(source: Path, folder: Path, suffix: str) -> Path:
    target = folder / (source.name + suffix)
    target.write_bytes(COMPRESS[suffix](source.read_bytes()))
    return target


@pytest.mark.parametrize("suffix", [".gz", ".xz"])
def test_a_compressed_model_and_observation_file_diagnose_like_the_plain_ones(tmp_path: Path, suffix: str) -> None:
    plain = mbd.Diagnoser(mbd.load_model(MODELS / "robot.xml"))
    packed_model = mbd.load_model(_compressed(MODELS / "robot.xml", tmp_path, suffix))
    assert packed_model.name == "robot"
    assert mbd.compile_model(packed_model).clauses == plain.theory.clauses


@pytest.mark.parametrize("suffix", [".gz", ".xz"])
def test_a_compressed_netlist_keeps_its_name_and_gates(tmp_path: Path, suffix: str) -> None:
    netlist = tmp_path / "c17.bench"
    netlist.write_bytes(lzma.decompress((REPO / "benchmarks" / "iscas85" / "c17.bench.xz").read_bytes()))
    plain = mbd.load_model(netlist)
    packed = mbd.load_model(_compressed(netlist, tmp_path, suffix))
    assert (packed.name, packed.format, sorted(packed.components)) == ("c17", "bench", sorted(plain.components))


@pytest.mark.parametrize("suffix", [".gz", ".xz"])
def test_a_compressed_scenario_reads_the_same_statements(tmp_path: Path, suffix: str) -> None:
    packed = read_scenario_file(str(_compressed(SCENARIO, tmp_path, suffix)))
    plain = read_scenario_file(str(SCENARIO))
    assert packed.observations == plain.observations and packed.truth == plain.truth


def test_the_command_line_diagnoses_a_compressed_catalog_with_a_compressed_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    catalog = REPO / "benchmarks" / "dxc" / "systems" / "c432.xml.xz"
    scenario = _compressed(SCENARIO, tmp_path, ".gz")
    assert main(["diagnose", str(catalog), str(scenario), "--format", "json"]) == 1
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("name", ["model.xml.xz", "model.xml.gz", "c17.bench.gz"])
def test_a_corrupt_compressed_file_is_one_line_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    bad = tmp_path / name
    bad.write_bytes(b"this is not compressed")
    status = main(["validate", str(bad)])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith(f"{bad}: cannot decompress")


def test_a_model_shipped_plain_is_still_read_plain(tmp_path: Path) -> None:
    copy = tmp_path / "robot.xml"
    shutil.copy(MODELS / "robot.xml", copy)
    assert mbd.load_model(copy).name == "robot"
