"""Reading input files, plain or compressed (``.gz``, ``.xz``), with errors that name the file.

Every reader of mbd (model XML, ``.bench`` netlists, DXC catalogs and scenarios)
opens its file here, so a compressed file is read like a plain one: ``c7552.xml.xz``
is a DXC catalog, ``c432.bench.gz`` a netlist.  The format is told by the name
without the compression suffix (:func:`plain_name`).
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Callable

from mbd.errors import MbdError, ModelError
from mbd.formats.input_file import is_regular_file, max_input_bytes, read_input

__all__ = ["COMPRESSIONS", "plain_name", "read_bytes", "read_text", "read_head"]


def _gunzip(data: bytes) -> bytes:
    import gzip

    return gzip.decompress(data)


def _unxz(data: bytes) -> bytes:
    import lzma

    return lzma.decompress(data)


#: Compression suffix -> decompressor of a whole file's bytes.
COMPRESSIONS: dict[str, Callable[[bytes], bytes]] = {".gz": _gunzip, ".xz": _unxz}

ErrorClass = Callable[..., MbdError]


def plain_name(path: str | os.PathLike[str]) -> str:
    """The file name without a compression suffix: ``"c880.xml"`` for ``.../c880.xml.xz``."""
    name = Path(path).name
    for suffix in COMPRESSIONS:
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return name


def _compression(path: str | os.PathLike[str]) -> str | None:
    name = Path(path).name.lower()
    return next((suffix for suffix in COMPRESSIONS if name.endswith(suffix)), None)


def _decompress(compression: str, data: bytes, limit: int) -> bytes:
    """The decompressed bytes, at most ``limit`` of them read (a bomb stops there); OSError when corrupt."""
    import gzip  # here, not at the top: a long-lived process reading plain files never holds them
    import lzma

    try:
        if compression == ".gz":
            with gzip.GzipFile(fileobj=io.BytesIO(data)) as zipped:
                return zipped.read(limit + 1)
        return lzma.LZMADecompressor().decompress(data, max_length=limit + 1)
    except (EOFError, lzma.LZMAError) as exc:
        raise OSError(str(exc)) from None


def read_bytes(path: str | os.PathLike[str], what: str = "file", error: ErrorClass = ModelError) -> bytes:
    """The bytes of a file, decompressed if its name ends in ``.gz`` or ``.xz``.

    The file is read by :func:`mbd.formats.input_file.read_input` (a regular file of at
    most the input limit, never blocking); decompressed, it may not exceed the same
    limit.  A missing, unreadable or corrupt file raises ``error(message, source)``.
    """
    source = str(path)
    data = read_input(path, f"{'an' if what[:1] in 'aeiou' else 'a'} {what}", error)
    compression = _compression(path)
    if compression is None:
        return data
    limit = max_input_bytes()
    try:
        plain = _decompress(compression, data, limit)
    except OSError as exc:
        raise error(f"cannot decompress {compression[1:]} file: {exc}", source) from None
    if len(plain) > limit:
        raise error(f"decompresses to more than the input limit of {limit} bytes", source)
    return plain


def read_text(path: str | os.PathLike[str], what: str = "file", error: ErrorClass = ModelError) -> str:
    """The UTF-8 text of a file, decompressed if compressed; the error names the line of a bad byte."""
    data = read_bytes(path, what, error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error("not a UTF-8 text file", str(path), data.count(b"\n", 0, exc.start) + 1) from None


def read_head(path: str | os.PathLike[str], size: int = 8192) -> bytes:
    """The first ``size`` bytes of the (decompressed) file; empty when it cannot be read."""
    if not is_regular_file(path):
        return b""  # a FIFO or a device: the reader that follows refuses it
    compression = _compression(path)
    if compression is None:
        try:
            with open(path, "rb") as handle:
                return handle.read(size)
        except OSError:
            return b""
    import gzip
    import lzma

    opener = gzip.open if compression == ".gz" else lzma.open
    try:
        with opener(path, "rb") as packed:
            return packed.read(size)
    except (OSError, EOFError, lzma.LZMAError):
        return b""
