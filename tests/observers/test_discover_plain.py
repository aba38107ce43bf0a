"""Plain Zenoh discovery: liveliness tokens and key prefixes to components."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.observers.discover.infer import infer
from mbd.observers.discover.plain import common_prefix, plain_participants, seen_of
from mbd.observers.discover.system import Seen, Topic
from mbd.observers.discover.watch import Watched
from mbd.observers.discover.writer import model_text
from tests.budget import examples

from .discover_helpers import load_text


def topics(*keys: str) -> dict[str, Topic]:
    return {k: Topic(id=k, key=k, arrivals=tuple(i * 0.1 for i in range(10))) for k in keys}


def owners(tokens: list[str], keys: list[str]) -> dict[str, tuple[str | None, tuple[str, ...]]]:
    participants, _ = plain_participants(tokens, topics(*keys))
    return {p.label: (p.token, p.publishes) for p in participants}


def test_a_key_belongs_to_the_token_named_in_one_of_its_chunks() -> None:
    found = owners(
        ["demo/alive/sensor", "demo/alive/filter", "demo/alive/logger"],
        ["demo/sensor/scan", "demo/sensor/status", "demo/filter/cloud"],
    )
    assert found == {
        "sensor": ("demo/alive/sensor", ("demo/sensor/scan", "demo/sensor/status")),
        "filter": ("demo/alive/filter", ("demo/filter/cloud",)),
        "logger": ("demo/alive/logger", ()),
    }


def test_without_tokens_the_first_chunk_below_the_common_prefix_names_the_component() -> None:
    found = owners([], ["robot/motion/delta", "robot/motion/odometry", "robot/vision/objects"])
    assert found == {
        "motion": (None, ("robot/motion/delta", "robot/motion/odometry")),
        "vision": (None, ("robot/vision/objects",)),
    }


def test_a_single_key_keeps_a_chunk_for_its_owner_and_one_for_itself() -> None:
    assert owners([], ["demo/sensor/scan"]) == {"sensor": (None, ("demo/sensor/scan",))}
    assert owners([], ["scan"]) == {"scan": (None, ("scan",))}


def test_tokens_that_end_alike_are_told_apart_by_more_chunks() -> None:
    found = owners(["a/alive/x", "b/alive/x", "c/alive/y"], ["c/y/data"])
    assert set(found) == {"a/alive/x", "b/alive/x", "y"}
    assert found["y"] == ("c/alive/y", ("c/y/data",))


def test_a_token_keyed_model_validates_with_one_liveliness_observer_per_token() -> None:
    watched = Watched(alive={"demo/alive/sensor", "demo/alive/quiet"})
    watched.arrivals["demo/sensor/scan"] = __import__("collections").deque(i * 0.05 for i in range(40))
    watched.calls["demo/sensor/reset"] = __import__("collections").deque(i * 0.5 for i in range(8))
    seen, naming = seen_of(watched, "tcp/127.0.0.1:7447", 2.0)
    model = load_text(model_text(infer(seen, naming=naming)))
    assert set(model.components) == {"sensor", "quiet"}
    kinds = sorted(
        (d.attributes["kind"], d.attributes.get("component") or d.attributes.get("connection")) for d in model.observers
    )
    assert kinds == [
        ("calls", "sensor.reset"),
        ("liveliness", "quiet"),
        ("liveliness", "sensor"),
        ("periodic", "sensor.scan"),
    ]
    assert model.connections["sensor.reset"].kind == "call"


chunk = st.sampled_from(["demo", "robot", "a", "b", "x", "y", "scan", "alive", "1", "odd name", "k:1"])
path = st.lists(chunk, min_size=1, max_size=4).map("/".join)


@settings(max_examples=examples(150), deadline=None)
@given(st.lists(path, max_size=5, unique=True), st.lists(path, max_size=8, unique=True))
def test_every_key_has_one_owner_every_token_one_component_and_the_model_validates(
    tokens: list[str], keys: list[str]
) -> None:
    participants, below = plain_participants(tokens, topics(*keys))
    owned = [k for p in participants for k in p.publishes]
    assert sorted(owned) == sorted(keys)
    assert sorted(p.token for p in participants if p.token is not None) == sorted(set(tokens))
    for key in keys:
        assert below[key] and tuple(key.split("/"))[-len(below[key]) :] == below[key]
    if participants:
        seen = Seen(tuple(participants), topics(*keys), "tcp/127.0.0.1:7447", 1.0)
        model = load_text(model_text(infer(seen, naming=below)))
        assert len(model.components) == len(participants)
        assert len(model.connections) == len(keys)


def test_the_common_prefix_is_the_longest_shared_chunk_prefix() -> None:
    assert common_prefix([("a", "b", "c"), ("a", "b"), ("a", "b", "d")]) == ("a", "b")
    assert common_prefix([("a",), ("b",)]) == ()
    assert common_prefix([]) == ()
