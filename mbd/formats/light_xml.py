"""Model files parsed with the standard library's expat: the same safety, a tenth of the memory.

A long-lived process that reads one model (``mbd supervise``) paid 4.5 MB of its resident
memory for lxml and libxml2; this parser builds the small element tree the model reader
walks (:class:`Element`: ``tag``, ``attrib``, ``get``, ``text``, ``sourceline``, the
children by iteration) with :mod:`xml.parsers.expat`.  The rules of
:mod:`mbd.formats.safe_xml` hold: a DOCTYPE is refused before parsing (no DTD, no
entities), nothing is fetched, comments and processing instructions are dropped, every
error is one :class:`~mbd.errors.ModelError` with the file and line, and nesting deeper
than :data:`MAX_DEPTH` is refused (lxml's limit).  Tags and attribute names in a
namespace read ``{uri}name`` as lxml writes them.  A file in an encoding expat does not
know (it knows UTF-8, UTF-16, ISO-8859-1 and US-ASCII) is parsed by
:func:`mbd.formats.safe_xml.parse_xml` instead.
"""

from __future__ import annotations

import os
import re
from typing import Iterator, overload
from xml.parsers import expat

from mbd.errors import ModelError
from mbd.formats.files import read_bytes

__all__ = ["Element", "Tree", "parse_xml_light", "local_name", "MAX_DEPTH"]

#: Deepest nesting accepted (lxml's default limit).
MAX_DEPTH = 256
_DOCTYPE = re.compile(rb"<!DOCTYPE")


class Element:
    """One element: what the model reader reads of it."""

    __slots__ = ("tag", "attrib", "text", "sourceline", "children")

    def __init__(self, tag: str, attrib: dict[str, str], sourceline: int) -> None:
        self.tag = tag
        self.attrib = attrib
        self.text: str | None = None
        self.sourceline = sourceline
        self.children: list[Element] = []

    @overload
    def get(self, key: str) -> str | None: ...

    @overload
    def get(self, key: str, default: str) -> str: ...

    def get(self, key: str, default: str | None = None) -> str | None:
        return self.attrib.get(key, default)

    def __iter__(self) -> Iterator[Element]:
        return iter(self.children)

    def __len__(self) -> int:
        return len(self.children)


class Tree:
    """A parsed document: :meth:`getroot`."""

    def __init__(self, root: Element) -> None:
        self._root = root

    def getroot(self) -> Element:
        return self._root


def local_name(tag: object) -> str:
    """The tag without its namespace; "" for comments and other non-elements."""
    if not isinstance(tag, str):
        return ""
    return tag.rsplit("}", 1)[-1]


def _name(name: str) -> str:
    return "{" + name if "}" in name else name


class _Refused(Exception):
    def __init__(self, message: str, line: int) -> None:
        super().__init__(message)
        self.message, self.line = message, line


def _from_lxml(element: object) -> Element:
    node = Element(str(element.tag), dict(element.attrib), int(element.sourceline or 0))  # type: ignore[attr-defined]
    node.text = element.text  # type: ignore[attr-defined]
    node.children = [_from_lxml(child) for child in element if isinstance(child.tag, str)]  # type: ignore[attr-defined]
    return node


def parse_xml_light(path: str | os.PathLike[str], what: str = "model file") -> Tree:
    """Parse an XML file safely into :class:`Element` objects; ``what`` names the kind of file in messages."""
    source = str(path)
    data = read_bytes(path, what)
    doctype = _DOCTYPE.search(data)
    if doctype is not None:
        line = data[: doctype.start()].count(b"\n") + 1
        raise ModelError(f"a DOCTYPE is not allowed in a {what} (no DTDs or entities)", source, line)
    parser = expat.ParserCreate(namespace_separator="}")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: list[Element] = []
    roots: list[Element] = []

    def start(name: str, attributes: dict[str, str]) -> None:
        if len(stack) >= MAX_DEPTH:
            raise _Refused(f"malformed XML: elements nested deeper than {MAX_DEPTH}", parser.CurrentLineNumber)
        element = Element(_name(name), {_name(k): v for k, v in attributes.items()}, parser.CurrentLineNumber)
        (stack[-1].children if stack else roots).append(element)
        stack.append(element)

    def end(name: str) -> None:
        stack.pop()

    def text(data: str) -> None:
        if stack and not stack[-1].children:  # what lxml calls .text: before the first child
            current = stack[-1]
            current.text = data if current.text is None else current.text + data

    def refuse_doctype(*_: object) -> None:
        raise _Refused(f"a DOCTYPE is not allowed in a {what} (no DTDs or entities)", parser.CurrentLineNumber)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.StartDoctypeDeclHandler = refuse_doctype
    parser.EntityDeclHandler = refuse_doctype
    try:
        parser.Parse(data, True)
    except _Refused as refused:
        raise ModelError(refused.message, source, refused.line) from None
    except expat.ExpatError as error:
        if error.code == expat.errors.codes[expat.errors.XML_ERROR_UNKNOWN_ENCODING]:
            from mbd.formats.safe_xml import parse_xml

            return Tree(_from_lxml(parse_xml(path, what).getroot()))
        message = expat.ErrorString(error.code) or "malformed XML"
        raise ModelError(f"malformed XML: {message}", source, error.lineno or None) from None
    except LookupError:  # an encoding Python has no codec for: lxml knows more, or says what is wrong
        from mbd.formats.safe_xml import parse_xml

        return Tree(_from_lxml(parse_xml(path, what).getroot()))
    except (ValueError, RecursionError) as error:
        raise ModelError(f"malformed XML: {error}", source) from None
    if not roots:
        raise ModelError("malformed XML: no element found", source, 1)
    return Tree(roots[0])
