"""Bad inputs for every reader of mbd: a corpus of good files, mutations of them, and hostile paths.

Each reader is named and takes a path; :func:`run_reader` runs it and sorts the
outcome: ``ok`` (read), ``error`` (one :class:`~mbd.errors.MbdError` naming the
file) or ``crash`` (anything else: another exception, a message of several lines or
one that does not name the file).  :func:`mutate` makes one bad input from a good
one with a ``random.Random``, so that hypothesis (in the tests) and a plain seeded
loop (in ``bench/``) draw from the same mutations:

* structure: an attribute value, an element's text or a JSON value replaced by a
  hostile one (huge and non-ASCII numbers, NaN, deep rules and chains of ``iff``,
  long names), a line repeated or dropped;
* bytes: truncation, flips, insertions and deletions, a splice of a hostile token;
* nesting: the whole input wrapped thousands of levels deep;
* entity tricks: billion laughs and external entities in a DOCTYPE;
* encodings: non-UTF-8 bytes, UTF-16, a NUL byte.

:data:`HOSTILE_PATHS` are what is not a file: a folder, a FIFO, a symlink to
``/dev/zero``, a symlink loop, a missing file, a name of 300 characters.
"""

from __future__ import annotations

import os
import random
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from mbd.errors import MbdError

__all__ = [
    "READERS",
    "CORPUS",
    "HOSTILE_PATHS",
    "Outcome",
    "mutate",
    "write_case",
    "hostile_path",
    "run_reader",
]

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "sam_models"
LIBRARY = REPO / "mbd" / "library"

# -- the good files -------------------------------------------------------------------------

C17_BENCH = """# c17
INPUT(1)
INPUT(2)
INPUT(3)
INPUT(6)
INPUT(7)
OUTPUT(22)
OUTPUT(23)
10 = NAND(1, 3)
11 = NAND(3, 6)
16 = NAND(2, 11)
19 = NAND(11, 7)
22 = NAND(10, 16)
23 = NAND(16, 19)
"""

_DXC_HEADER = (
    '<?xml version="1.0"?>\n<systemCatalog xmlns="urn:org:dx-competition:system">\n'
    "<systems><system><systemName>t</systemName><components>\n"
)


def _comp(name: str, kind: str) -> str:
    return f"<component><name>{name}</name><componentType>{kind}</componentType></component>\n"


def _conn(a: str, b: str) -> str:
    return f"<connection><c1>{a}</c1><c2>{b}</c2></connection>\n"


DXC_CATALOG = (
    _DXC_HEADER
    + _comp("i1", "port")
    + _comp("i2", "port")
    + _comp("o1", "port")
    + _comp("g1", "nand2")
    + _comp("g1.i1", "wire")
    + _comp("g1.i2", "wire")
    + _comp("g1.o", "wire")
    + "</components><connections>\n"
    + _conn("g1.o", "o1")
    + _conn("g1.i1", "i1")
    + _conn("g1.i2", "i2")
    + "</connections></system></systems></systemCatalog>\n"
)

DXC_SCENARIO = """sensors @0 { i1 = true, i2 = true, o1 = false };
faultInjection @5000 isInjection = true, fault = { g1 = faulty }, parameters = {};
sensors @6000 { i1 = true, i2 = true, o1 = true };
ambiguityGroup @7000 size = 1, minCardinality = 1, diagnoses = { { g1 } };
normalizationFactor = 1.0000000000;
"""

HISTORY = """{"format": 1, "entries": [
  {"kind": "attempt", "at": 12.5, "wall": 1765800000.0, "restart_set": ["CAN", "MO"], "outcome": "failed", "detail": ""},
  {"kind": "recovered", "at": 20.0, "wall": 1765800010.0}
]}
"""

INCLUDING_MODEL = """<?xml version="1.0"?>
<model name="with-include" format="1">
  <include href="parts.xml"/>
  <component name="m" type="motor"/>
  <component name="w" type="encoder"/>
  <rule>motor_on(m) implies wheels_rotating(m)</rule>
  <rule>wheels_rotating(m) iff wheels_rotating(w)</rule>
</model>
"""


def _shipped(pattern: str) -> list[tuple[str, bytes]]:
    return [(p.name, p.read_bytes()) for p in sorted(MODELS.glob(pattern))]


#: reader -> good files (name, bytes) that the reader reads without error.
CORPUS: dict[str, list[tuple[str, bytes]]] = {
    "model": _shipped("*.xml") + [("hardware.xml", (REPO / "mbd" / "library" / "hardware.xml").read_bytes())],
    "include": [("parts.xml", (REPO / "mbd" / "library" / "hardware.xml").read_bytes())],
    "observations": [
        f for n in ("can_deadlock", "healthy", "laser_dead", "mo_deadlock") for f in _shipped(f"obs/{n}.json")
    ],
    "bench": [("c17.bench", C17_BENCH.encode())],
    "dxc-catalog": [("t.xml", DXC_CATALOG.encode())],
    "dxc-scenario": [("t.scn", DXC_SCENARIO.encode())],
    "history": [("history.json", HISTORY.encode())],
}

# -- hostile pieces ----------------------------------------------------------------------------

HOSTILE_VALUES: tuple[str, ...] = (
    "",
    " ",
    "-1",
    "0",
    "²",
    "١٢",
    "1_0",
    "0x10",
    "9" * 4301,
    "9" * 30,
    "1e999",
    "-1e999",
    "NaN",
    "nan",
    "inf",
    "1.5",
    "1e-400",
    "x" * 300,
    "x" * 100_000,
    "a b",
    "not " * 1000 + "a",
    "(" * 2000 + "a" + ")" * 2000,
    " iff ".join(f"a{i}" for i in range(24)),
    " implies ".join(["a"] * 2000),
    "a and",
    "a(b",
    "self",
    "AB(x)",
    "correct(",
    "&lt;",
    "&amp;amp;",
    "\u202e",
    "\u00e9t\u00e9",
    "\U0001f600",
    "..",
    "../../etc/passwd",
    "/etc/passwd",
    "http://example.invalid/x.xml",
    "//host/x",
    "lib/../../x.xml",
    "hardware",
    "nonexistent",
)

HOSTILE_JSON: tuple[str, ...] = (
    "[" * 2000 + "]" * 2000,
    '{"a":' * 2000 + "1" + "}" * 2000,
    "9" * 4301,
    "-" + "9" * 5000,
    "1e999",
    "NaN",
    "Infinity",
    "-Infinity",
    "null",
    "true",
    "[]",
    "{}",
    '""',
    '"' + "x" * 100_000 + '"',
    "1.5",
    "-0",
    '{"observations": {}}',
    '[["MO"], 5]',
    '"\\ud800"',
    "[" * 50 + "]" * 50,
)

HOSTILE_TOKENS: tuple[bytes, ...] = (
    b"<",
    b">",
    b"&",
    b'"',
    b"'",
    b"]]>",
    b"<!--",
    b"-->",
    b"<?xml version='1.0'?>",
    b"&x;",
    b"&#0;",
    b"&#xD800;",
    b"\x00",
    b"\xff\xfe",
    b"\xc3\x28",
    b"\xed\xa0\x80",
    b"\r",
    b"\t" * 100,
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b":",
    b";",
    b"=",
    b"@",
    b"(",
    b")",
    b"#",
    b"\n" * 50,
    b"INPUT(",
    b"= NAND(",
    b"sensors @1 {",
    b"</model>",
    b"<model>",
    b"<include href='x'/>",
    b"<include library='nope'/>",
)

BILLION_LAUGHS = (
    b'<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
    + b"".join(b'<!ENTITY lol%d "%s">' % (i, (b"&lol%d;" % (i - 1) if i > 1 else b"&lol;") * 10) for i in range(1, 10))
    + b"]>\n"
)
EXTERNAL_ENTITY = b'<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
PARAMETER_ENTITY = b'<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY % p SYSTEM "http://example.invalid/x.dtd"> %p;]>\n'


def _strip_prolog(data: bytes) -> bytes:
    return re.sub(rb"^\s*<\?xml[^>]*\?>\s*", b"", data)


# -- mutations -----------------------------------------------------------------------------------


def _truncate(data: bytes, rng: random.Random) -> bytes:
    return data[: rng.randrange(max(1, len(data)))]


def _bytes(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        at = rng.randrange(len(out) + 1)
        choice = rng.randrange(3)
        if choice == 0 and out:
            out[min(at, len(out) - 1)] = rng.randrange(256)
        elif choice == 1:
            out[at:at] = bytes([rng.randrange(256)])
        elif out:
            del out[at : at + rng.randint(1, 16)]
    return bytes(out)


def _splice(data: bytes, rng: random.Random) -> bytes:
    at = rng.randrange(len(data) + 1)
    return data[:at] + rng.choice(HOSTILE_TOKENS) * rng.choice((1, 1, 2, 50)) + data[at:]


def _attribute(data: bytes, rng: random.Random) -> bytes:
    spots = list(re.finditer(rb'="([^"]*)"', data))
    if not spots:
        return _splice(data, rng)
    spot = rng.choice(spots)
    value = rng.choice(HOSTILE_VALUES).replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
    return data[: spot.start(1)] + value.encode("utf-8") + data[spot.end(1) :]


def _text(data: bytes, rng: random.Random) -> bytes:
    spots = list(re.finditer(rb">([^<>]+)<", data)) or list(re.finditer(rb"[A-Za-z0-9_]+", data))
    if not spots:
        return _splice(data, rng)
    spot = rng.choice(spots)
    group = 1 if spot.re.groups else 0
    value = rng.choice(HOSTILE_VALUES).replace("&", "&amp;").replace("<", "&lt;")
    return data[: spot.start(group)] + value.encode("utf-8") + data[spot.end(group) :]


def _json_value(data: bytes, rng: random.Random) -> bytes:
    spots = list(re.finditer(rb"(?<=[:\[,])\s*(\"[^\"]*\"|-?[0-9.eE+]+|true|false|null|\[[^\[\]]*\])", data))
    if not spots:
        return _splice(data, rng)
    spot = rng.choice(spots)
    return data[: spot.start(1)] + rng.choice(HOSTILE_JSON).encode() + data[spot.end(1) :]


def _lines(data: bytes, rng: random.Random) -> bytes:
    lines = data.split(b"\n")
    at = rng.randrange(len(lines))
    if rng.random() < 0.5:
        lines[at:at] = [lines[at]] * rng.choice((1, 2, 1000))
    else:
        del lines[at]
    return b"\n".join(lines)


def _nesting(data: bytes, rng: random.Random) -> bytes:
    depth = rng.choice((100, 2000, 20_000))
    if data.lstrip().startswith((b"<", b"<?")):
        body = _strip_prolog(data)
        at = body.find(b">") + 1
        return body[:at] + b"<x>" * depth + b"</x>" * depth + body[at:]
    if data.lstrip().startswith((b"{", b"[")):
        return b"[" * depth + data + b"]" * depth
    return b"(" * depth + data + b")" * depth


def _entities(data: bytes, rng: random.Random) -> bytes:
    head = rng.choice((BILLION_LAUGHS, EXTERNAL_ENTITY, PARAMETER_ENTITY))
    body = _strip_prolog(data)
    at = body.find(b">") + 1 if body.startswith(b"<") else 0
    reference = rng.choice((b"&lol9;", b"&xxe;", b""))
    return head + body[:at] + reference + body[at:]


def _encoding(data: bytes, rng: random.Random) -> bytes:
    choice = rng.randrange(4)
    if choice == 0:
        return data.decode("utf-8", "replace").encode("utf-16")
    if choice == 1:
        at = rng.randrange(len(data) + 1)
        return data[:at] + b"\xff\xfe\xfd" + data[at:]
    if choice == 2:
        return data.decode("utf-8", "replace").encode("latin-1", "replace").replace(b"e", b"\xe9")
    return data.replace(b" ", b"\x00", 1)


MUTATIONS: dict[str, Callable[[bytes, random.Random], bytes]] = {
    "truncate": _truncate,
    "bytes": _bytes,
    "splice": _splice,
    "attribute": _attribute,
    "text": _text,
    "json-value": _json_value,
    "lines": _lines,
    "nesting": _nesting,
    "entities": _entities,
    "encoding": _encoding,
}


def mutate(data: bytes, rng: random.Random, rounds: int | None = None) -> tuple[bytes, list[str]]:
    """One bad input made from ``data`` by one to three mutations; returns it and their names."""
    names: list[str] = []
    for _ in range(rounds if rounds is not None else rng.choice((1, 1, 1, 2, 3))):
        name = rng.choice(sorted(MUTATIONS))
        data = MUTATIONS[name](data, rng)
        names.append(name)
    return data, names


# -- hostile paths -------------------------------------------------------------------------------

HOSTILE_PATHS = ("folder", "fifo", "dev-zero", "symlink-loop", "missing", "long-name", "empty", "dangling")


def hostile_path(folder: Path, kind: str, suffix: str) -> Path:
    """A path of ``kind`` (one of :data:`HOSTILE_PATHS`) in ``folder``, named with ``suffix``."""
    path = folder / f"{kind}{suffix}"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")
    elif kind == "symlink-loop":
        path.symlink_to(path)
    elif kind == "long-name":
        path = folder / ("n" * 300 + suffix)
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "dangling":
        path.symlink_to(folder / "nowhere")
    return path


# -- the readers ----------------------------------------------------------------------------------


def _theory(model_path: Path | str) -> object:
    from mbd.models.compiler import compile_model
    from mbd.models.reader import load_model

    return compile_model(load_model(model_path))


def _read_model(path: Path) -> object:
    from mbd.models.compiler import compile_model
    from mbd.models.reader import load_model

    return compile_model(load_model(path))


_THEORIES: dict[str, object] = {}


def _theory_for(name: str, path: Path) -> object:
    if name not in _THEORIES:
        _THEORIES[name] = _theory(path)
    return _THEORIES[name]


def _read_observations(path: Path) -> object:
    from mbd.models.observations import load_observations

    return load_observations(path, _theory_for("robot", MODELS / "robot.xml"))  # type: ignore[arg-type]


def _read_scenario(path: Path) -> object:
    from mbd.models.observations import load_observations

    folder = path.parent
    catalog = folder / "catalog-for-scenario.xml"
    if not catalog.exists():
        catalog.write_text(DXC_CATALOG)
    return load_observations(path, _theory_for("dxc", catalog))  # type: ignore[arg-type]


def _read_history(path: Path) -> object:
    from mbd.repair.history import RepairHistory

    return RepairHistory(path).entries


#: reader -> (file suffix, function reading a path; raises MbdError for bad input).
READERS: dict[str, tuple[str, Callable[[Path], object]]] = {
    "model": (".xml", _read_model),
    "include": (".xml", _read_model),  # the mutated file is included by a good model
    "observations": (".json", _read_observations),
    "bench": (".bench", _read_model),
    "dxc-catalog": (".xml", _read_model),
    "dxc-scenario": (".scn", _read_scenario),
    "history": (".json", _read_history),
}


def write_case(folder: Path, reader: str, data: bytes) -> tuple[Path, Path]:
    """Write one input for ``reader`` into ``folder``; returns (path to read, path of the bad bytes)."""
    suffix = READERS[reader][0]
    target = folder / f"input{suffix}"
    target.write_bytes(data)
    if reader == "include":
        (folder / "parts.xml").write_bytes(data)
        main = folder / "main.xml"
        main.write_text(INCLUDING_MODEL)
        return main, folder / "parts.xml"
    return target, target


@dataclass(frozen=True)
class Outcome:
    """What one reader did with one input."""

    kind: str  # "ok", "error" or "crash"
    message: str
    seconds: float
    has_line: bool = False


def run_reader(reader: str, path: Path, also: Path | None = None) -> Outcome:
    """Run ``reader`` on ``path``; an MbdError must be one line naming ``path`` (or ``also``)."""
    read = READERS[reader][1]
    started = time.perf_counter()
    try:
        read(path)
    except MbdError as error:
        took = time.perf_counter() - started
        text = str(error)
        names = {str(path), str(also) if also is not None else str(path), str(LIBRARY / "hardware.xml")}
        if "\n" in text or len(text) > 2000:
            return Outcome("crash", f"message of {len(text)} characters or several lines: {text[:200]}", took)
        if error.source not in names and not any(text.startswith(n) for n in names):
            return Outcome("crash", f"message names another file: {text[:300]}", took)
        return Outcome("error", text, took, error.line is not None)
    except RecursionError as error:
        return Outcome("crash", f"RecursionError: {str(error)[:200]}", time.perf_counter() - started)
    except Exception as error:  # noqa: BLE001 - this is what the fuzzer looks for
        return Outcome("crash", f"{type(error).__name__}: {str(error)[:300]}", time.perf_counter() - started)
    return Outcome("ok", "", time.perf_counter() - started)
