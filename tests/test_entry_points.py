"""The light entry-point reader finds what importlib.metadata finds (mbd/entry_points.py)."""

from __future__ import annotations

import sys
from importlib.metadata import entry_points as reference
from pathlib import Path

import pytest

from mbd.entry_points import entry_points

GROUPS = ("mbd.commands", "mbd.observation_sources", "mbd.observers", "mbd.validators", "console_scripts", "pytest11")


@pytest.mark.parametrize("group", GROUPS)
def test_the_installed_entry_points_are_the_ones_importlib_metadata_finds(group: str) -> None:
    ours = sorted((e.name, e.value) for e in entry_points(group))
    theirs = sorted((e.name, e.value) for e in reference(group=group))
    assert ours == theirs


def test_an_entry_point_loads_its_object_and_a_shadowed_distribution_counts_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for folder, value in (("first", "json:dumps"), ("second", "json:loads")):
        info = tmp_path / folder / "demo_plugin-1.0.dist-info"
        info.mkdir(parents=True)
        (info / "entry_points.txt").write_text(
            f"# a comment\n[other]\nx = os:sep\n\n[mbd.test]\n fmt = {value} [extra]\n"
        )
    monkeypatch.setattr(sys, "path", [str(tmp_path / "first"), str(tmp_path / "second"), *sys.path])
    found = entry_points("mbd.test")
    assert [(e.name, e.value) for e in found] == [("fmt", "json:dumps [extra]")]
    import json

    assert found[0].load() is json.dumps
    assert sorted((e.name, e.value) for e in found) == sorted((e.name, e.value) for e in reference(group="mbd.test"))
