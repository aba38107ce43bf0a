"""Reading one input file: only a regular file, only up to a sane size, never blocking.

Every reader of mbd (model XML and its includes, observation JSON, ``.bench``
netlists, DXC catalogs and scenarios, repair histories) takes its bytes from
:func:`read_input`.  A FIFO given as a model would block ``open`` forever and a
symlink to ``/dev/zero`` would be read without end; so the file is opened with
``O_NONBLOCK`` (opening a FIFO then returns at once), checked with ``fstat`` on
the open descriptor (no race between the check and the read: a symlink is judged
by what it points to), refused unless it is a regular file, and read to at most
:data:`MAX_INPUT_BYTES` bytes (``$MBD_MAX_INPUT_BYTES`` overrides it).  Every
refusal is one :class:`~mbd.errors.MbdError` of the caller's class naming the file.
"""

from __future__ import annotations

import errno
import os
import stat
from typing import Callable

from mbd.errors import MbdError, ModelError

__all__ = ["MAX_INPUT_BYTES", "max_input_bytes", "read_input", "read_input_text", "is_regular_file"]

#: Largest input file read (bytes): 64 MiB, ten times the largest DXC catalog.
MAX_INPUT_BYTES = 64 * 1024 * 1024
#: Environment variable that sets another limit (bytes).
MAX_INPUT_ENV = "MBD_MAX_INPUT_BYTES"

ErrorClass = Callable[..., MbdError]

_KINDS = (
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def max_input_bytes() -> int:
    """The limit in force: ``$MBD_MAX_INPUT_BYTES`` when it is a whole number, else :data:`MAX_INPUT_BYTES`."""
    text = os.environ.get(MAX_INPUT_ENV, "")
    return int(text) if text.isascii() and text.isdigit() and len(text) < 20 else MAX_INPUT_BYTES


def _refusal(exc: OSError, what: str) -> str:
    if exc.errno == errno.ENOENT:
        return "file not found"
    if exc.errno == errno.EISDIR:
        return f"is a folder: only a regular file is read as {what}"
    if exc.errno == errno.ENAMETOOLONG:
        return "the file name is too long"
    if exc.errno == errno.ELOOP:
        return "too many levels of symbolic links"
    if exc.errno == errno.ENOTDIR:
        return "a part of the path is not a folder"
    return f"cannot read file: {exc.strerror or exc}"


def read_input(path: str | os.PathLike[str], what: str = "input", error: ErrorClass = ModelError) -> bytes:
    """The bytes of the regular file ``path``; ``error(message, source)`` for anything else.

    ``what`` names the kind of input in messages ("a model file", "an observation file").
    """
    source = os.fspath(path)
    source = source if isinstance(source, str) else source.decode("utf-8", "replace")
    limit = max_input_bytes()
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise error(_refusal(exc, what), source) from None
    except ValueError:  # an embedded NUL byte
        raise error("the file name holds a NUL character", source) from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise error(f"is a folder: only a regular file is read as {what}", source)
        if not stat.S_ISREG(info.st_mode):
            kind = next((name for test, name in _KINDS if test(info.st_mode)), "not a regular file")
            raise error(f"is {kind}: only a regular file is read as {what}", source)
        if info.st_size > limit:
            raise error(f"is {info.st_size} bytes, over the input limit of {limit} bytes ({MAX_INPUT_ENV})", source)
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise error(f"grew past the input limit of {limit} bytes while being read", source)
        return b"".join(chunks)
    except OSError as exc:
        raise error(_refusal(exc, what), source) from None
    finally:
        os.close(fd)


def read_input_text(path: str | os.PathLike[str], what: str = "input", error: ErrorClass = ModelError) -> str:
    """The UTF-8 text of the regular file ``path`` (a leading byte-order mark is dropped).

    Text that is not UTF-8 is refused with the line of the first bad byte.
    """
    data = read_input(path, what, error)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise error("not a UTF-8 text file", os.fspath(path), line) from None


def is_regular_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a regular file (following symlinks); False for any error, never raises."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False
