"""From participants with publications and subscriptions to a model: guessed inputs and
weak dependencies, cycles left out, unpublished topics, and diagnoses that name the
node whose outputs stopped."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.observers.discover.infer import infer
from mbd.observers.discover.system import Participant, Seen, Topic
from mbd.observers.discover.writer import model_text
from mbd.search.diagnose import Diagnoser
from tests.budget import examples

from .discover_helpers import load_text

TICKS = tuple(i * 0.1 for i in range(30))


def ros_seen(nodes: dict[str, tuple[list[str], list[str]]], quiet: tuple[str, ...] = (), ros: bool = False) -> Seen:
    """A system of ``nodes`` (name: published and subscribed topics); with ``ros`` its
    nodes and topics carry their ROS 2 names, else they are keyed as on plain Zenoh."""
    names = {t for pubs, subs in nodes.values() for t in [*pubs, *subs]}
    published = {t for pubs, _ in nodes.values() for t in pubs}
    topics = {
        t: Topic(
            id=t,
            ros_topic=t if ros else None,
            ros_type="std_msgs/msg/String" if ros else None,
            key=f"0{t}/std_msgs::msg::dds_::String_/RIHS01_00" if ros else t.strip("/"),
            arrivals=() if t in quiet else TICKS,
        )
        for t in names
        if t in published
    }
    participants = tuple(
        Participant(
            label=n,
            token=f"@ros2_lv/0/*/*/*/NN/%/%/{n.strip('/')}" if ros else f"alive{n}",
            ros_node=n if ros else None,
            publishes=tuple(p),
            subscribes=tuple(s),
        )
        for n, (p, s) in nodes.items()
    )
    return Seen(participants, topics, "tcp/127.0.0.1:7447", 3.0, ros_domain=0 if ros else None)


PIPELINE = {
    "/laser": (["/scan"], []),
    "/filter": (["/scan_filtered"], ["/scan"]),
    "/talker": (["/chatter"], []),
    "/listener": ([], ["/chatter", "/cmd_vel"]),
}


def test_a_subscriber_depends_weakly_on_the_publishers_and_its_outputs_take_the_topic_as_input() -> None:
    found = infer(ros_seen(PIPELINE, ros=True))
    text = model_text(found)
    model = load_text(text)
    assert sorted((d.component, d.on, d.strength) for d in found.dependencies) == [
        ("filter", "laser", "weak"),
        ("listener", "talker", "weak"),
    ]
    assert [(o.connection, o.inputs) for o in model.components["filter"].outputs] == [("scan_filtered", ("scan",))]
    assert model.components["listener"].outputs == ()
    assert "GUESSED" in text and "/cmd_vel: subscribed by listener but published by nobody" in text
    assert "cmd_vel" not in model.connections


def test_killing_the_first_node_of_a_pipeline_is_diagnosed_as_that_node() -> None:
    model = load_text(model_text(infer(ros_seen(PIPELINE))))
    observations = {
        "correct_processes(laser)": False,
        "correct(scan)": False,
        "correct(scan_filtered)": False,
        "correct_processes(filter)": True,
        "correct(chatter)": True,
    }
    assert Diagnoser(model).diagnose(observations).diagnoses == [["laser"]]
    hung = {**observations, "correct_processes(laser)": True, "correct(scan)": True}
    assert Diagnoser(model).diagnose(hung).diagnoses == [["filter"]]


def test_a_dependency_that_would_close_a_cycle_is_left_out_and_said() -> None:
    found = infer(ros_seen({"/a": (["/x"], ["/y"]), "/b": (["/y"], ["/x"])}))
    assert [(d.component, d.on) for d in found.dependencies] == [("a", "b")]
    assert [(d.component, d.on) for d in found.cyclic] == [("b", "a")]
    assert "would close a cycle: b on a" in model_text(found)
    load_text(model_text(found))


def test_a_topic_with_too_few_samples_is_a_connection_without_an_observer() -> None:
    found = infer(ros_seen({"/t": (["/slow", "/fast"], [])}, quiet=("/slow",)))
    text = model_text(found)
    model = load_text(text)
    assert set(model.connections) == {"slow", "fast"}
    assert [d.attributes.get("connection") for d in model.observers if d.attributes["kind"] == "periodic"] == ["fast"]
    assert "too few" in text


def test_nodes_of_one_name_in_two_namespaces_get_two_components() -> None:
    found = infer(ros_seen({"/r1/laser": (["/r1/scan"], []), "/r2/laser": (["/r2/scan"], [])}, ros=True))
    load_text(model_text(found))
    assert sorted(c.name for c in found.components) == ["r1.laser", "r2.laser"]


topic = st.sampled_from(["/a", "/b", "/c", "/d", "/ns/e"])
node = st.tuples(st.lists(topic, max_size=3, unique=True), st.lists(topic, max_size=3, unique=True))


@settings(max_examples=examples(100), deadline=None)
@given(st.dictionaries(st.sampled_from(["/n1", "/n2", "/n3", "/x/n1", "/n4"]), node, min_size=1, max_size=5))
def test_any_graph_gives_a_valid_acyclic_model_with_every_wanted_dependency_kept_or_reported(
    nodes: dict[str, tuple[list[str], list[str]]],
) -> None:
    found = infer(ros_seen(nodes))
    load_text(model_text(found))  # validates: in particular no dependency cycle
    names = {c.participant.label: c.name for c in found.components}
    wanted = {
        (names[s], names[p])
        for s, (_, subs) in nodes.items()
        for p, (pubs, _) in nodes.items()
        if s != p and set(subs) & set(pubs)
    }
    got = {(d.component, d.on) for d in [*found.dependencies, *found.cyclic]}
    assert got == wanted


@settings(max_examples=examples(60), deadline=None)
@given(st.dictionaries(st.sampled_from(["/n1", "/n2", "/n3", "/n4", "/n5"]), node, min_size=1, max_size=5), st.data())
def test_a_killed_node_of_any_graph_is_the_one_diagnosis_when_what_it_feeds_stops(
    nodes: dict[str, tuple[list[str], list[str]]], data: st.DataObject
) -> None:
    found = infer(ros_seen(nodes))
    model = load_text(model_text(found))
    killed = data.draw(st.sampled_from(sorted(c.name for c in found.components)))
    # simulate the fault: a publisher stops producing a topic when it is the killed node or when
    # an input of that output stopped; a topic stops when every publisher of it stopped producing it
    produced = {(c.name, output): set(inputs) for c in found.components for output, inputs in c.outputs}
    stopped: set[str] = set()
    changed = True
    while changed:
        changed = False
        for conn in found.connections:
            if conn.name not in stopped and all(
                p == killed or produced[(p, conn.name)] & stopped for p in conn.publishers
            ):
                stopped.add(conn.name)
                changed = True
    observations = {f"correct({c.name})": c.name not in stopped for c in found.connections}
    observations.update({f"correct_processes({c.name})": c.name != killed for c in found.components})
    assert Diagnoser(model).diagnose(observations).diagnoses == [[killed]]
