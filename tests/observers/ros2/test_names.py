"""Token keys and data keys exactly as rmw_zenoh writes them."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mbd.observers.ros2.names import (
    Token,
    TokenError,
    data_key,
    dds_type,
    parse_token,
    ros_type,
    token_key,
)
from mbd.observers.ros2.wire import Attachment, type_hash

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
# rmw_zenoh's own examples of tokens (its design notes), domain 2
LISTENER_NODE = "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
TALKER_PUB = (
    "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/"
    f"{STRING_HASH}/::,7:,:,:,,"
)
LISTENER_SUB = (
    "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
    f"{STRING_HASH}/::,10:,:,:,,"
)


def test_the_string_type_hash_is_the_one_of_rmw_zenohs_example_key() -> None:
    assert type_hash("std_msgs/msg/String") == STRING_HASH
    assert data_key(0, "/chatter", "std_msgs/msg/String", STRING_HASH) == (
        f"0/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
    )
    assert data_key(0, "/robot1/chatter", "std_msgs/msg/String", STRING_HASH).startswith("0/robot1/chatter/")


def test_rmw_zenohs_example_tokens_parse_to_their_nodes_and_topics() -> None:
    node = parse_token(LISTENER_NODE)
    assert (node.domain, node.kind, node.node_name, node.namespace, node.enclave) == (2, "NN", "/listener", "/", "")
    assert node.session == "aac3178e146ba6f1fc6e6a4085e77f21" and node.node_id == node.entity_id == "0"
    pub = parse_token(TALKER_PUB)
    assert (pub.kind, pub.node_name, pub.name, pub.type, pub.type_hash, pub.qos) == (
        "MP",
        "/talker",
        "/chatter",
        "std_msgs/msg/String",
        STRING_HASH,
        "::,7:,:,:,,",
    )
    assert pub.data_key() == f"2/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
    sub = parse_token(LISTENER_SUB)
    assert (sub.kind, sub.node_name, sub.entity_id) == ("MS", "/listener", "10")
    for key in (LISTENER_NODE, TALKER_PUB, LISTENER_SUB):
        assert token_key(parse_token(key)) == key


def test_a_namespaced_node_mangles_its_slashes() -> None:
    token = Token(
        2,
        "ab",
        "1",
        "5",
        "MP",
        "",
        "/robot1/arm",
        "talker",
        "/robot1/arm/chatter",
        "std_msgs/msg/String",
        STRING_HASH,
        "::,10:,:,:,,",
    )
    key = token_key(token)
    assert "/%robot1%arm/talker/%robot1%arm%chatter/" in key
    assert parse_token(key) == token and parse_token(key).node_name == "/robot1/arm/talker"


@pytest.mark.parametrize(
    "key, why",
    [
        ("robot/alive/x", "does not start"),
        ("@ros2_lv/x/ab/0/0/NN/%/%/n", "domain"),
        ("@ros2_lv/0/ab/0/0/XX/%/%/n", "kind"),
        ("@ros2_lv/0/ab/0/0/NN/%/%", "chunks"),
        ("@ros2_lv/0/ab/0/1/MP/%/%/n/%chatter/std_msgs::msg::dds_::String_/RIHS01_x", "chunks"),
        ("@ros2_lv/0/ab/0/1/MP/%/%/n/%chatter/String/RIHS01_x/q", "DDS type"),
    ],
)
def test_a_malformed_token_says_what_is_wrong(key: str, why: str) -> None:
    with pytest.raises(TokenError, match=why):
        parse_token(key)


_ident = st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True)
_ros_name = st.lists(_ident, min_size=1, max_size=3).map(lambda parts: "/" + "/".join(parts))


@pytest.mark.live
@given(
    domain=st.integers(0, 232),
    session=st.from_regex(r"[0-9a-f]{32}", fullmatch=True),
    node_id=st.integers(0, 99),
    entity=st.integers(0, 999),
    kind=st.sampled_from(["NN", "MP", "MS", "SS", "SC"]),
    namespace=st.one_of(st.just("/"), _ros_name),
    node=_ident,
    name=_ros_name,
    package=_ident,
    type_short=st.from_regex(r"[A-Z][A-Za-z0-9]{0,6}", fullmatch=True),
    depth=st.integers(1, 100),
)
def test_parse_token_inverts_token_key(
    domain: int,
    session: str,
    node_id: int,
    entity: int,
    kind: str,
    namespace: str,
    node: str,
    name: str,
    package: str,
    type_short: str,
    depth: int,
) -> None:
    if kind == "NN":
        token = Token(domain, session, str(node_id), str(node_id), kind, "", namespace, node)
    else:
        token = Token(
            domain,
            session,
            str(node_id),
            str(entity),
            kind,
            "",
            namespace,
            node,
            name,
            f"{package}/msg/{type_short}",
            "RIHS01_" + "0" * 64,
            f"::,{depth}:,:,:,,",
        )
    key = token_key(token)
    assert parse_token(key) == token
    # independent check of the layout: the chunks rmw_zenoh's notes list, in their order
    chunks = key.split("/")
    assert chunks[:6] == ["@ros2_lv", str(domain), session, str(node_id), token.entity_id, kind]
    assert chunks[7] == ("%" if namespace == "/" else namespace.replace("/", "%"))
    if kind != "NN":
        assert chunks[9] == name.replace("/", "%")
        assert chunks[10] == f"{package}::msg::dds_::{type_short}_"


def test_type_names_convert_both_ways_and_refuse_others() -> None:
    assert dds_type("sensor_msgs/msg/LaserScan") == "sensor_msgs::msg::dds_::LaserScan_"
    assert ros_type("example_interfaces::srv::dds_::AddTwoInts_") == "example_interfaces/srv/AddTwoInts"
    for bad in ("LaserScan", "sensor_msgs/LaserScan", "a/b/c/d"):
        with pytest.raises(ValueError):
            dds_type(bad)


@given(
    sequence=st.integers(-(2**63), 2**63 - 1),
    stamp=st.integers(-(2**63), 2**63 - 1),
    gid=st.binary(min_size=16, max_size=16),
)
def test_an_attachment_is_sequence_timestamp_length_and_gid(sequence: int, stamp: int, gid: bytes) -> None:
    encoded = Attachment(sequence, stamp, gid).encode()
    assert len(encoded) == 33
    assert int.from_bytes(encoded[:8], "little", signed=True) == sequence
    assert int.from_bytes(encoded[8:16], "little", signed=True) == stamp
    assert encoded[16] == 16 and encoded[17:] == gid
    assert Attachment.decode(encoded) == Attachment(sequence, stamp, gid)


def test_a_short_attachment_is_refused() -> None:
    with pytest.raises(ValueError):
        Attachment.decode(b"\x01" * 20)
