"""The one XML parser of mbd, on lxml, safe for files from anywhere.

A document with a DOCTYPE is rejected (no DTD, no entities: that closes entity
expansion and external-entity attacks), the parser never touches the network,
comments and processing instructions are dropped, and every error is one
:class:`~mbd.errors.ModelError` naming the file and line.  Compressed files
(``.gz``, ``.xz``) are read transparently (:mod:`mbd.formats.files`).
"""

from __future__ import annotations

import os
import re

from lxml import etree

from mbd.errors import ModelError
from mbd.formats.files import read_bytes
from mbd.formats.light_xml import local_name

__all__ = ["parse_xml", "local_name"]

_DOCTYPE = re.compile(rb"<!DOCTYPE")


def parse_xml(path: str | os.PathLike[str], what: str = "model file", huge_tree: bool = False) -> etree._ElementTree:
    """Parse an XML file safely; ``what`` names the kind of file in messages.

    ``huge_tree`` lifts lxml's limits on depth and text size, for large
    generated catalogs from a trusted source.
    """
    source = str(path)
    data = read_bytes(path, what)
    doctype = _DOCTYPE.search(data)
    if doctype is not None:
        line = data[: doctype.start()].count(b"\n") + 1
        raise ModelError(f"a DOCTYPE is not allowed in a {what} (no DTDs or entities)", source, line)
    parser = etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=huge_tree,
        remove_comments=True,
        remove_pis=True,
    )
    try:
        tree = etree.ElementTree(etree.fromstring(data, parser, base_url=source))
    except etree.XMLSyntaxError as exc:
        where: int | None = exc.lineno if exc.lineno else None
        message = exc.msg.split(", line ")[0] if exc.msg else "malformed XML"
        raise ModelError(f"malformed XML: {message}", source, where) from None
    if tree.docinfo.doctype:
        raise ModelError(f"a DOCTYPE is not allowed in a {what} (no DTDs or entities)", source, 1)
    return tree
