"""load_json means exactly json.loads: the same value, or the same error, on any input; is_json_object
says exactly whether json.loads gives a dict."""

from __future__ import annotations

import json
import math
from typing import Any

from hypothesis import given
from hypothesis import strategies as st

from mbd.observers.json_payload import is_json_object, load_json

values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=5), children, max_size=4),
    max_leaves=20,
)


def same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


def outcome(parse: Any, payload: bytes | str) -> tuple[str, Any]:
    try:
        return "value", parse(payload)
    except (ValueError, RecursionError) as problem:
        return type(problem).__name__, str(problem)


@given(values)
def test_every_document_python_writes_parses_to_the_same_value(value: Any) -> None:
    payload = json.dumps(value).encode()  # NaN, Infinity and big integers included
    assert same(load_json(payload), json.loads(payload))


#: Bytes, text, and text made of JSON's own characters (the near misses).
payloads = (
    st.binary(max_size=40)
    | st.text(max_size=40).map(str.encode)
    | st.from_regex(rb"[\[\]{}\" 0-9eE.+\-:,a-z\\]{0,40}", fullmatch=True)
)


@given(payloads)
def test_any_bytes_give_json_loads_value_or_its_very_error(payload: bytes) -> None:
    mine, theirs = outcome(load_json, payload), outcome(json.loads, payload)
    assert mine[0] == theirs[0]
    assert same(mine[1], theirs[1]) if mine[0] == "value" else mine == theirs


def test_a_lone_surrogate_and_a_deep_document_behave_as_in_json_loads() -> None:
    assert load_json(b'"\\ud800"') == json.loads(b'"\\ud800"')
    deep = b"[" * 5000 + b"]" * 5000
    assert outcome(load_json, deep) == outcome(json.loads, deep)


@given(st.binary(max_size=80) | st.from_regex(rb"[0-9a.]{0,60}", fullmatch=True))
def test_the_long_number_check_finds_a_run_of_19_digits_exactly_when_a_regex_does(payload: bytes) -> None:
    import re

    from mbd.observers.json_payload import _has_long_number

    assert _has_long_number(payload) == (re.search(rb"[0-9]{19}", payload) is not None)


@given(st.lists(payloads, min_size=1, max_size=6))
def test_a_payload_parsed_again_gives_json_loads_value_every_time(sequence: list[bytes]) -> None:
    # the last payload and its value are remembered: repeats, and a str after the same bytes
    for payload in [p for p in sequence for _ in range(2)] + [p.decode("latin-1") for p in sequence]:
        mine, theirs = outcome(load_json, payload), outcome(json.loads, payload)
        assert mine[0] == theirs[0]
        assert same(mine[1], theirs[1]) if mine[0] == "value" else mine == theirs


def test_the_same_sample_seen_by_two_observers_is_parsed_once() -> None:
    payload = b'{"x": 1, "seq": 41}'
    first = load_json(payload)
    assert load_json(bytes(payload)) is first  # equal bytes of another sample object
    assert load_json(b'{"x": 1, "seq": 42}') == {"x": 1, "seq": 42}


#: Objects among the payloads: a document Python writes, inside braces or as it is.
objects = values.map(lambda v: json.dumps({"v": v}).encode()) | values.map(lambda v: json.dumps(v).encode())


@given(payloads | objects)
def test_is_json_object_is_true_exactly_when_json_loads_gives_a_dict(payload: bytes) -> None:
    kind, value = outcome(json.loads, payload)
    assert is_json_object(payload) is (kind == "value" and isinstance(value, dict))


def test_is_json_object_on_what_orjson_refuses_but_json_loads_reads() -> None:
    assert is_json_object(b'{"x": NaN}')  # not strict JSON: json.loads decides
    assert is_json_object('{"x": 1}'.encode("utf-16"))
    assert is_json_object(b'{"big": 123456789012345678901234567890}')
    assert not is_json_object(b"[" * 5000 + b"]" * 5000)
    assert not is_json_object(b'{"x": 1')
