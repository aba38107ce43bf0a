"""Reading input files, plain or compressed (``.gz``, ``.xz``), with errors that name the file.

Every reader of mbd (model XML, ``.bench`` netlists, DXC catalogs and scenarios)
opens its file here, so a compressed file is read like a plain one: ``c7552.xml.xz``
is a DXC catalog, ``c432.bench.gz`` a netlist.  The format is told by the name
without the compression suffix (:func:`plain_name`).
"""

from __future__ import annotations

import gzip
import lzma
import os
from pathlib import Path
from typing import Callable

from mbd.errors import MbdError, ModelError

__all__ = ["COMPRESSIONS", "plain_name", "read_bytes", "read_text", "read_head"]

#: Compression suffix -> decompressor of a whole file's bytes.
COMPRESSIONS: dict[str, Callable[[bytes], bytes]] = {".gz": gzip.decompress, ".xz": lzma.decompress}

ErrorClass = Callable[[str, str], MbdError]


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


def read_bytes(path: str | os.PathLike[str], what: str = "file", error: ErrorClass = ModelError) -> bytes:
    """The bytes of a file, decompressed if its name ends in ``.gz`` or ``.xz``.

    A missing, unreadable or corrupt file raises ``error(message, source)``.
    """
    source = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise error("file not found", source) from None
    except IsADirectoryError:
        raise error(f"is a folder, not a {what}", source) from None
    except OSError as exc:
        raise error(f"cannot read file: {exc.strerror}", source) from None
    compression = _compression(path)
    if compression is None:
        return data
    try:
        return COMPRESSIONS[compression](data)
    except (OSError, EOFError, lzma.LZMAError) as exc:
        raise error(f"cannot decompress {compression[1:]} file: {exc}", source) from None


def read_text(path: str | os.PathLike[str], what: str = "file", error: ErrorClass = ModelError) -> str:
    """The UTF-8 text of a file, decompressed if compressed."""
    data = read_bytes(path, what, error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise error("not a UTF-8 text file", str(path)) from None


def read_head(path: str | os.PathLike[str], size: int = 8192) -> bytes:
    """The first ``size`` bytes of the (decompressed) file; empty when it cannot be read."""
    compression = _compression(path)
    try:
        if compression == ".gz":
            with gzip.open(path, "rb") as zipped:
                return zipped.read(size)
        if compression == ".xz":
            with lzma.open(path, "rb") as packed:
                return packed.read(size)
        with open(path, "rb") as handle:
            return handle.read(size)
    except (OSError, EOFError, lzma.LZMAError):
        return b""
