"""The component graph of a model, laid out by networkx and drawn as SVG on the server.

Nodes are the model's components (the seed's SAM, Definition 11, and the typed
hardware and environment components of Chapter 7); edges are its connections
(producer to consumer, labelled with the connection) and its dependencies
(strong solid, weak dashed; ``x -> y``: x depends on y, so restarting y restarts
x when strong).  Layers are the topological generations of the data flow
(:func:`networkx.topological_generations`, over the condensation where there
are cycles), placed by :func:`networkx.multipartite_layout`; components without
connections form the last layer.  Each node is ``<g class="node"
data-component=NAME data-state=STATE>``: the page recolours a node by setting
``data-state``, never by redrawing.
"""

from __future__ import annotations

from html import escape

import networkx as nx

from mbd.models.model import Model

__all__ = ["component_graph", "graph_svg", "NODE_WIDTH", "NODE_HEIGHT"]

NODE_WIDTH, NODE_HEIGHT = 70, 28
_MARGIN = 48


def component_graph(model: Model) -> nx.MultiDiGraph:
    """Components as nodes; ``kind="connection"`` and ``kind="dependency"`` edges."""
    graph = nx.MultiDiGraph()
    producers: dict[str, list[str]] = {}
    for component in model.components.values():
        graph.add_node(component.name, type=component.type or "", processes=component.processes)
        for output in component.outputs:
            producers.setdefault(output.connection, []).append(component.name)
    for component in model.components.values():
        for output in component.outputs:
            for connection in output.inputs:
                for producer in producers.get(connection, ()):
                    graph.add_edge(producer, component.name, kind="connection", label=connection)
    for dependency in model.dependencies:
        graph.add_edge(dependency.component, dependency.on, kind="dependency", label=dependency.strength)
    return graph


def _layers(model: Model, graph: nx.MultiDiGraph) -> dict[str, int]:
    flow = nx.DiGraph()
    flow.add_nodes_from(graph.nodes)
    flow.add_edges_from((u, v) for u, v, kind in graph.edges(data="kind") if kind == "connection")
    connected = {n for n in flow if flow.degree(n) > 0 or model.components[n].outputs}
    condensed = nx.condensation(flow.subgraph(connected))
    layer: dict[str, int] = {}
    depth = 0
    for depth, generation in enumerate(nx.topological_generations(condensed)):
        for group in generation:
            for name in condensed.nodes[group]["members"]:
                layer[name] = depth
    last = depth + 1 if layer else 0
    for name in graph.nodes:
        layer.setdefault(name, last)
    return layer


def graph_svg(model: Model, width: int = 900) -> str:
    """The graph as one SVG document (names escaped; no script, no external reference)."""
    graph = component_graph(model)
    layers = _layers(model, graph)
    nx.set_node_attributes(graph, layers, "layer")
    count = max(layers.values(), default=0) + 1
    height = max(160, 92 * count)
    positions = (
        nx.multipartite_layout(graph, subset_key="layer", align="horizontal")
        if len(graph) > 1
        else {n: (0.0, 0.0) for n in graph}
    )
    xs = [float(p[0]) for p in positions.values()] or [0.0]
    ys = [float(p[1]) for p in positions.values()] or [0.0]
    span_x, span_y = (max(xs) - min(xs)) or 1.0, (max(ys) - min(ys)) or 1.0
    place: dict[str, tuple[float, float]] = {}
    for name, (px, py) in positions.items():
        x = _MARGIN + (float(px) - min(xs)) / span_x * (width - 2 * _MARGIN)
        # layer 0 at the top: multipartite puts the first subset at the bottom of y
        y = _MARGIN + (float(py) - min(ys)) / span_y * (height - 2 * _MARGIN)
        place[name] = (round(x, 1), round(y, 1))
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="graph" viewBox="0 0 {width} {height}" '
        f'width="{width}" height="{height}" role="img" aria-label="component graph of {escape(model.name)}">',
        "<defs>"
        '<marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse">'
        '<path d="M 0 0 L 10 5 L 0 10 z" class="arrowhead"/></marker>'
        '<marker id="arrow-dep" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse">'
        '<path d="M 0 0 L 10 5 L 0 10 z" class="arrowhead-dep"/></marker>'
        "</defs>",
    ]
    labels: dict[tuple[str, str], list[str]] = {}
    for u, v, data in graph.edges(data=True):
        if data["kind"] == "connection":
            labels.setdefault((u, v), []).append(str(data["label"]))
    for (u, v), names in sorted(labels.items()):
        (x1, y1), (x2, y2) = _clip(place[u], place[v]), _clip(place[v], place[u])
        title = escape(", ".join(sorted(set(names))))
        parts.append(
            f'<g class="edge connection" data-from="{escape(u)}" data-to="{escape(v)}"><title>{u} produces {title} for {v}</title>'
            f'<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" marker-end="url(#arrow)"/>'
            f'<text x="{round((x1 + x2) / 2, 1)}" y="{round((y1 + y2) / 2 - 3, 1)}">{title}</text></g>'
        )
    for u, v, data in graph.edges(data=True):
        if data["kind"] != "dependency":
            continue
        (x1, y1), (x2, y2) = _clip(place[u], place[v]), _clip(place[v], place[u])
        # bend dependencies aside so they do not hide the connections
        mx, my = (x1 + x2) / 2 + (y2 - y1) * 0.25, (y1 + y2) / 2 - (x2 - x1) * 0.25
        strength = escape(str(data["label"]))
        parts.append(
            f'<g class="edge dependency {strength}" data-from="{escape(u)}" data-to="{escape(v)}">'
            f"<title>{escape(u)} depends on {escape(v)} ({strength})</title>"
            f'<path d="M {x1} {y1} Q {round(mx, 1)} {round(my, 1)} {x2} {y2}" marker-end="url(#arrow-dep)"/></g>'
        )
    for name in graph.nodes:
        x, y = place[name]
        kind = graph.nodes[name]["type"]
        label = escape(name)
        tip = f"{label} ({escape(kind)})" if kind else label
        parts.append(
            f'<g class="node" id="node-{label}" data-component="{label}" data-state="running">'
            f"<title>{tip}: running</title>"
            f'<rect x="{x - NODE_WIDTH / 2}" y="{y - NODE_HEIGHT / 2}" width="{NODE_WIDTH}" height="{NODE_HEIGHT}" rx="6"/>'
            f'<text x="{x}" y="{y + 4}">{label}</text></g>'
        )
    parts.append("</svg>")
    return "\n".join(parts)


def _clip(start: tuple[float, float], end: tuple[float, float]) -> tuple[float, float]:
    """The point where the segment from ``start`` to ``end`` leaves ``start``'s box."""
    (x1, y1), (x2, y2) = start, end
    dx, dy = x2 - x1, y2 - y1
    if dx == 0 and dy == 0:
        return start
    scale = min(NODE_WIDTH / 2 / abs(dx) if dx else float("inf"), NODE_HEIGHT / 2 / abs(dy) if dy else float("inf"))
    return round(x1 + dx * scale, 1), round(y1 + dy * scale, 1)
