"""The expat model parser against lxml's safe parser: the same trees, the same refusals."""

from __future__ import annotations

from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape, quoteattr

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.errors import ModelError
from mbd.formats.light_xml import MAX_DEPTH, parse_xml_light
from mbd.formats.safe_xml import parse_xml
from tests.budget import examples

NAMES = st.sampled_from(["model", "component", "output", "input", "a", "b-c", "x_1"])
TEXT = st.text(
    alphabet=st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")) | st.sampled_from(["\n", "\t", " "]),
    max_size=8,
)


@st.composite
def documents(draw: st.DrawFn, depth: int = 0) -> str:
    tag = draw(NAMES)
    attributes = draw(st.dictionaries(NAMES, TEXT, max_size=3))
    head = "".join(f" {k}={quoteattr(v)}" for k, v in attributes.items())
    children = draw(st.lists(documents(depth + 1), max_size=0 if depth > 3 else 3))
    inner = escape(draw(TEXT))
    if draw(st.booleans()):
        inner += "<!-- a comment -->" + escape(draw(TEXT))
    for child in children:
        inner += child + draw(st.sampled_from(["", "\n  ", "tail"]))
    return f"<{tag}{head}>{inner}</{tag}>"


def tree(element: Any) -> tuple[object, ...]:
    children = [c for c in element if isinstance(c.tag, str)]
    return (
        element.tag,
        dict(element.attrib),
        element.text or None,
        element.sourceline,
        tuple(tree(c) for c in children),
    )


@pytest.mark.live
@settings(max_examples=examples(150), deadline=None)
@given(documents())
def test_random_documents_give_the_tree_lxml_gives(tmp_path_factory: pytest.TempPathFactory, text: str) -> None:
    path = tmp_path_factory.mktemp("xml") / "m.xml"
    path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n' + text, encoding="utf-8")
    assert tree(parse_xml_light(path).getroot()) == tree(parse_xml(path).getroot())


@pytest.mark.parametrize(
    "text, line, words",
    [
        ("<model>\n<component>\n</model>\n", 3, "malformed XML"),
        ('<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY e "x">]>\n<model>&e;</model>', 2, "DOCTYPE"),
        ("", 1, "malformed XML"),
        ("<model>\n" + "<a>" * (MAX_DEPTH + 5), None, "nested deeper"),
        ("<model>&undefined;</model>", 1, "malformed XML"),
        ('<?xml version="1.0" encoding="NaN"?>\n<model/>\n', 1, "encoding"),  # no codec of that name
    ],
)
def test_bad_documents_are_one_model_error_with_the_line(
    tmp_path: Path, text: str, line: int | None, words: str
) -> None:
    path = tmp_path / "bad.xml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ModelError) as refused:
        parse_xml_light(path)
    assert words in str(refused.value)
    if line is not None:
        assert refused.value.line == line


def test_namespaces_and_an_encoding_expat_lacks_read_as_lxml_reads_them(tmp_path: Path) -> None:
    spaced = tmp_path / "ns.xml"
    spaced.write_text('<m:model xmlns:m="urn:x" m:name="n"><m:component name="A"/></m:model>', encoding="utf-8")
    assert tree(parse_xml_light(spaced).getroot()) == tree(parse_xml(spaced).getroot())
    latin = tmp_path / "cp.xml"
    latin.write_bytes('<?xml version="1.0" encoding="windows-1252"?>\n<model name="\u20ac"/>'.encode("cp1252"))
    assert parse_xml_light(latin).getroot().get("name") == "\u20ac"
