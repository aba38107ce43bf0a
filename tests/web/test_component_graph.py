"""The component graph: one node per component, its connections and dependencies, as SVG."""

from __future__ import annotations

from pathlib import Path

from lxml import etree

import mbd
from mbd.web.graph import component_graph, graph_svg

MODELS = Path(__file__).resolve().parents[2] / "sam_models"
SVG = "{http://www.w3.org/2000/svg}"


def test_the_robot_graph_has_every_component_connection_and_dependency() -> None:
    model = mbd.load_model(str(MODELS / "msl.xml"))
    graph = component_graph(model)
    assert set(graph.nodes) == set(model.components)
    connections = {(u, v, d["label"]) for u, v, d in graph.edges(data=True) if d["kind"] == "connection"}
    assert ("CAN", "MO", "CAN_1") in connections
    dependencies = {(u, v, d["label"]) for u, v, d in graph.edges(data=True) if d["kind"] == "dependency"}
    assert dependencies == {(d.component, d.on, d.strength) for d in model.dependencies}


def test_the_svg_has_one_node_per_component_inside_the_picture() -> None:
    model = mbd.load_model(str(MODELS / "msl.xml"))
    root = etree.fromstring(graph_svg(model).encode())
    nodes = root.findall(f"{SVG}g[@class='node']")
    assert sorted(n.get("data-component") for n in nodes) == sorted(model.components)
    assert {n.get("data-state") for n in nodes} == {"running"}
    width, height = (float(v) for v in root.get("viewBox").split()[2:])
    for n in nodes:
        rect = n.find(f"{SVG}rect")
        assert 0 <= float(rect.get("x")) and float(rect.get("x")) + float(rect.get("width")) <= width
        assert 0 <= float(rect.get("y")) and float(rect.get("y")) + float(rect.get("height")) <= height
    assert len(root.findall(f"{SVG}g[@class='edge dependency strong']")) == sum(
        d.strength == "strong" for d in model.dependencies
    )
    assert b"<script" not in graph_svg(model).encode()


def test_a_single_component_and_odd_names_are_drawn_safely(tmp_path: Path) -> None:
    path = tmp_path / "one.xml"
    path.write_text('<model name="a&amp;b"><component name="x-1.y"/></model>')
    svg = graph_svg(mbd.load_model(str(path)))
    root = etree.fromstring(svg.encode())
    assert [n.get("data-component") for n in root.findall(f"{SVG}g[@class='node']")] == ["x-1.y"]
    assert "a&amp;b" in svg
