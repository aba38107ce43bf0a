"""Request and reply over Zenoh queryables: one serving side, one calling side, one error shape.

Every method call, launcher operation and fault hook of a supervised stack is a Zenoh
query whose payload is a JSON object and whose answer is a JSON object.  This module
is the only place that speaks that protocol: the launcher
(:class:`mbd.repair.zenoh_server.ProcessControlServer`), the robot's services and its
simulator serve with :class:`RequestServer`; every caller goes through
:func:`ask` (its limits given by the caller), which :func:`call` wraps with this module's
limits and :func:`mbd.repair.zenoh_control.ask` with the launcher's.

The error shape: a request that fails is answered ``{"error": "<one-line message>"}``,
a request that succeeds with the handler's object.  On the calling side an error
answer (or Zenoh's error reply) becomes :class:`RequestError` and nothing else.

The serving side, :class:`RequestServer`, guards its owner against any one request
(the habit of Erlang/OTP's ``gen_server``: a bad request is the caller's problem, the
server goes on):

* the Zenoh callback only checks the payload's size (``max_bytes``, default
  :data:`MAX_REQUEST_BYTES`) and puts the query into a *bounded* queue (``capacity``,
  default :data:`DEFAULT_CAPACITY`); when the queue is full the query is refused at
  once with an error reply (``"<name> is busy: ..."``), so a flood neither grows
  memory nor delays what is queued;
* the payload's nesting depth is measured on the raw bytes (:func:`json_depth`) and
  refused above ``max_depth`` (default :data:`MAX_DEPTH`) *before* it is parsed; the
  parse refuses ``NaN``/``Infinity``, integers of more than :data:`MAX_INT_DIGITS`
  digits and any top level but an object;
* each request runs in its own ``try``: whatever the handler raises becomes an error
  reply, and the worker takes the next request;
* requests are answered either by a thread of the server's own (``threaded=True``)
  or from the owner's loop (:meth:`RequestServer.poll`), as a service answers its
  method calls holding its work lock.  An owner that needs two lanes (the launcher:
  process changes in order on one, status reads on the other) makes two servers.

The calling side, :func:`call` (waits for the answer) and :func:`call_nowait`
(answers go to a callback), refuses a timeout that is not a finite number in
``(0, MAX_TIMEOUT]`` and a payload over :data:`MAX_REQUEST_BYTES`, and reads at
most :data:`MAX_REPLY_BYTES` of an answer.

The ``get_*`` functions read one field of a parsed request strictly (type, range,
length) and raise :class:`BadRequest` naming the field.
"""

from __future__ import annotations

import json
import math
import queue
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import zenoh

from mbd.errors import MbdError
from mbd.formats import strict_json

__all__ = [
    "MAX_REQUEST_BYTES",
    "MAX_REPLY_BYTES",
    "MAX_DEPTH",
    "MAX_INT_DIGITS",
    "MAX_TIMEOUT",
    "DEFAULT_CAPACITY",
    "BadRequest",
    "RequestError",
    "Answer",
    "Handler",
    "RequestServer",
    "ask",
    "call",
    "call_nowait",
    "check_timeout",
    "json_depth",
    "parse_request",
    "get_str",
    "get_names",
    "get_float",
    "get_int",
    "get_bool",
]

#: Largest request payload accepted or sent (bytes).
MAX_REQUEST_BYTES = 64 * 1024
#: Largest answer payload the calling side reads (bytes).
MAX_REPLY_BYTES = 1024 * 1024
#: Deepest nesting of arrays and objects accepted in a request or an answer.
MAX_DEPTH = 16
#: Longest integer literal accepted in a request (digits).
MAX_INT_DIGITS = strict_json.MAX_INT_DIGITS
#: Longest a caller may wait for one answer (seconds).
MAX_TIMEOUT = 600.0
#: Requests a server queues before it refuses new ones.
DEFAULT_CAPACITY = 64
#: Longest error message put on the wire (characters).
MAX_ERROR_CHARS = 500


class BadRequest(ValueError):
    """A request that is malformed: too large, too deep, not JSON, or a field of the wrong kind."""


class RequestError(MbdError):
    """An error answer, or no answer at all (``answered`` is False), to a request sent with :func:`call`."""

    def __init__(self, message: str, key: str, answered: bool = True) -> None:
        super().__init__(message)
        self.key = key
        self.answered = answered


@dataclass(frozen=True)
class Answer:
    """A handler's answer with something to do once it is sent (``then``), such as ending the process."""

    value: Mapping[str, Any]
    then: Callable[[], None] | None = None


#: A request handler: the parsed request object in, the answer object out; raising answers with an error.
Handler = Callable[[dict[str, Any]], "Mapping[str, Any] | Answer"]


def _one_line(text: str, limit: int = MAX_ERROR_CHARS) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def json_depth(data: bytes) -> int:
    """The deepest nesting of arrays and objects in ``data``, measured without parsing it."""
    return strict_json.json_depth(data)[0]


def parse_request(data: bytes, max_bytes: int = MAX_REQUEST_BYTES, max_depth: int = MAX_DEPTH) -> dict[str, Any]:
    """A request payload as a JSON object; :class:`BadRequest` if it is too large, too deep or not one.

    An empty payload is the empty object.
    """
    if len(data) > max_bytes:
        raise BadRequest(f"the request is {len(data)} bytes, over the limit of {max_bytes}")
    if not data.strip():
        return {}
    depth, _ = strict_json.json_depth(data, max_depth)
    if depth > max_depth:
        raise BadRequest(f"the request nests deeper than the limit of {max_depth}")
    try:
        value = strict_json.parse(data.decode("utf-8"), max_depth)
    except UnicodeDecodeError:
        raise BadRequest("the request is not UTF-8") from None
    except strict_json.JsonInputError as error:
        raise BadRequest(f"the request is refused: {error.message} (character {error.offset})") from None
    if not isinstance(value, dict):
        raise BadRequest(f"the request must be a JSON object, not {type(value).__name__}")
    return value


def _payload_bytes(payload: zenoh.ZBytes | None) -> bytes:
    return payload.to_bytes() if payload is not None else b""


@dataclass
class _Route:
    key: str
    handler: Handler
    queryable: Any = field(default=None)


class RequestServer:
    """Serves JSON requests on Zenoh keys through one bounded queue and one worker.

    ``threaded`` starts the worker thread (named ``name``); otherwise the owner calls
    :meth:`poll` from its own loop.  :meth:`route` declares one key with its handler;
    :meth:`close` undeclares every key, refuses what is still queued and stops the
    worker.
    """

    def __init__(
        self,
        session: zenoh.Session,
        name: str,
        *,
        capacity: int = DEFAULT_CAPACITY,
        threaded: bool = True,
        max_bytes: int = MAX_REQUEST_BYTES,
        max_depth: int = MAX_DEPTH,
    ) -> None:
        if capacity < 1:
            raise ValueError("a request server needs a capacity of at least 1")
        self.session = session
        self.name = name
        self.capacity = capacity
        self.max_bytes = max_bytes
        self.max_depth = max_depth
        self.refused = 0
        self.answered = 0
        self.failed = 0
        self._queue: queue.Queue[tuple[_Route, zenoh.Query] | None] = queue.Queue(maxsize=capacity)
        self._routes: list[_Route] = []
        self._closed = threading.Event()
        self._worker: threading.Thread | None = None
        if threaded:
            self._worker = threading.Thread(target=self._work, name=name, daemon=True)
            self._worker.start()

    def __enter__(self) -> RequestServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- declaring ---------------------------------------------------------
    def route(self, key: str, handler: Handler) -> None:
        """Answer queries on ``key`` with ``handler``."""
        route = _Route(key, handler)
        route.queryable = self.session.declare_queryable(key, lambda query: self._enqueue(route, query))
        self._routes.append(route)

    def pending(self) -> int:
        """How many requests wait in the queue."""
        return self._queue.qsize()

    # -- the Zenoh callback: check the size, enqueue or refuse ---------------
    def _enqueue(self, route: _Route, query: zenoh.Query) -> None:
        if self._closed.is_set():
            self._refuse(query, f"{self.name} is shutting down")
            return
        payload = query.payload
        size = len(payload) if payload is not None else 0
        if size > self.max_bytes:
            self._refuse(query, f"the request is {size} bytes, over the limit of {self.max_bytes}")
            return
        try:
            self._queue.put_nowait((route, query))
        except queue.Full:
            self._refuse(query, f"{self.name} is busy: {self.capacity} requests are queued; try again")

    def _refuse(self, query: zenoh.Query, message: str) -> None:
        self.refused += 1
        try:
            query.reply(query.key_expr, json.dumps({"error": _one_line(message)}))
        except zenoh.ZError:
            pass
        finally:
            query.drop()

    # -- answering ---------------------------------------------------------
    def poll(self, budget: int | None = None) -> int:
        """Answer queued requests without waiting (at most ``budget``); returns how many."""
        done = 0
        while budget is None or done < budget:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                break
            if item is None:
                break
            self._answer(*item)
            done += 1
        return done

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            self._answer(*item)

    def _answer(self, route: _Route, query: zenoh.Query) -> None:
        then: Callable[[], None] | None = None
        try:
            try:
                request = parse_request(_payload_bytes(query.payload), self.max_bytes, self.max_depth)
                result = route.handler(request)
                if isinstance(result, Answer):
                    then = result.then
                    result = result.value
                text = json.dumps(dict(result))
            except MbdError as error:
                self._reply_error(query, str(error))
            except (BadRequest, ValueError, KeyError, TypeError) as error:
                self._reply_error(query, str(error) if not isinstance(error, KeyError) else f"missing {error}")
            except Exception as error:  # noqa: BLE001 - the worker survives any one request
                self._reply_error(query, f"internal error in {self.name}: {type(error).__name__}: {error}")
            else:
                self.answered += 1
                query.reply(query.key_expr, text)
        except zenoh.ZError:
            pass  # the caller is gone; nothing to answer
        finally:
            query.drop()
        if then is not None:
            then()

    def _reply_error(self, query: zenoh.Query, message: str) -> None:
        self.failed += 1
        query.reply(query.key_expr, json.dumps({"error": _one_line(message)}))

    def close(self) -> None:
        """Undeclare every key, refuse what is queued, stop the worker."""
        self._closed.set()
        for route in self._routes:
            try:
                route.queryable.undeclare()
            except zenoh.ZError:
                pass
        self._routes.clear()
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                break
            if item is not None:
                self._refuse(item[1], f"{self.name} is shutting down")
        if self._worker is not None:
            try:
                self._queue.put_nowait(None)
            except queue.Full:
                pass
            self._worker.join(timeout=5)


# -- the calling side --------------------------------------------------------
def check_timeout(timeout: float) -> float:
    """``timeout`` if it is a finite number of seconds in (0, :data:`MAX_TIMEOUT`]; else BadRequest."""
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)):
        raise BadRequest(f"a timeout must be a number of seconds, not {type(timeout).__name__}")
    if not math.isfinite(timeout) or timeout <= 0 or timeout > MAX_TIMEOUT:
        raise BadRequest(f"a timeout of {timeout!r} s is not in (0, {MAX_TIMEOUT:g}]")
    return float(timeout)


def _encode(key: str, request: Mapping[str, Any]) -> str:
    text = json.dumps(dict(request), allow_nan=False)
    if len(text) > MAX_REQUEST_BYTES:
        raise BadRequest(f"a request of {len(text)} bytes to {key} is over the limit of {MAX_REQUEST_BYTES}")
    return text


def _decode_answer(key: str, payload: zenoh.ZBytes | None) -> dict[str, Any]:
    try:
        return parse_request(_payload_bytes(payload), MAX_REPLY_BYTES, MAX_DEPTH)
    except BadRequest as error:
        raise RequestError(f"{key} answered with something that is not an answer: {error}", key) from None


def ask(
    session: zenoh.Session,
    key: str,
    request: Mapping[str, Any],
    timeout: float,
    *,
    max_wait: float = MAX_TIMEOUT,
    max_answer: int = MAX_REPLY_BYTES,
) -> dict[str, Any]:
    """Send one JSON query to ``key`` and return the first JSON-object answer.

    Waits ``timeout`` seconds (a positive finite number, else :class:`BadRequest`) but never
    more than ``max_wait``, and reads no answer over ``max_answer`` bytes.  Raises
    :class:`RequestError`: ``answered`` False when nobody answered in time, True for an
    error reply, an answer too big, not JSON, not an object, or ``{"error": ...}``."""
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not math.isfinite(timeout) or timeout <= 0:
        raise BadRequest(f"a query timeout must be a positive finite number, not {timeout!r}")
    wait = min(timeout, max_wait)
    for reply in session.get(key, payload=json.dumps(dict(request), allow_nan=False), timeout=wait):
        if reply.ok is None:
            error = reply.err.payload.to_string() if reply.err is not None else "error reply"
            if error == "Timeout":  # Zenoh's own reply when the time ran out: nobody answered
                break
            raise RequestError(error[:200], key)
        payload = reply.ok.payload.to_bytes()
        if len(payload) > max_answer:
            raise RequestError(f"answer of {len(payload)} bytes is too big", key)
        try:
            answer = json.loads(payload)
        except (ValueError, RecursionError):
            raise RequestError("the answer is not JSON", key) from None
        if not isinstance(answer, dict):
            raise RequestError("the answer is not a JSON object", key)
        if "error" in answer:
            raise RequestError(str(answer["error"])[:300], key)
        return answer
    raise RequestError(f"nobody answered {key} within {wait:g} s", key, answered=False)


def call(session: zenoh.Session, key: str, request: Mapping[str, Any], timeout: float) -> dict[str, Any]:
    """Send ``request`` to ``key`` and wait at most ``timeout`` seconds for the answer.

    Returns the first answer object; raises :class:`RequestError` for an error answer
    (its message) or for no answer (``answered`` False), :class:`BadRequest` for a
    timeout or request this side refuses to send.
    """
    wait = check_timeout(timeout)
    _encode(key, request)
    return ask(session, key, request, wait)


def call_nowait(
    session: zenoh.Session,
    key: str,
    request: Mapping[str, Any],
    timeout: float,
    on_answer: Callable[[dict[str, Any]], None] | None = None,
) -> None:
    """Send ``request`` to ``key`` without waiting; ``on_answer`` gets each good answer object.

    ``on_answer`` runs on a Zenoh thread: it must only store or enqueue.  Error answers
    and malformed answers are dropped.
    """
    wait = check_timeout(timeout)
    payload = _encode(key, request)

    def handler(reply: zenoh.Reply) -> None:
        if on_answer is None or reply.ok is None:
            return
        try:
            answer = _decode_answer(key, reply.ok.payload)
        except RequestError:
            return
        if "error" not in answer:
            on_answer(answer)

    session.get(key, handler=handler, payload=payload, timeout=wait)


# -- strict fields of a parsed request -------------------------------------------
_MISSING: Any = object()


def _field(request: Mapping[str, Any], name: str, default: Any) -> Any:
    if name in request:
        return request[name]
    if default is _MISSING:
        raise BadRequest(f"the request needs a field {name!r}")
    return default


def get_str(request: Mapping[str, Any], name: str, default: Any = _MISSING, max_len: int = 200) -> Any:
    """Field ``name`` as a string of at most ``max_len`` characters (or ``default`` when absent)."""
    value = _field(request, name, default)
    if value is default and name not in request:
        return value
    if not isinstance(value, str):
        raise BadRequest(f"field {name!r} must be a string, not {type(value).__name__}")
    if len(value) > max_len:
        raise BadRequest(f"field {name!r} is {len(value)} characters long, over {max_len}")
    return value


def get_names(request: Mapping[str, Any], name: str, max_items: int = 100, max_len: int = 200) -> list[str]:
    """Field ``name`` as a list of at most ``max_items`` strings (empty when absent)."""
    value = request.get(name, [])
    if not isinstance(value, list):
        raise BadRequest(f"field {name!r} must be a list of names, not {type(value).__name__}")
    if len(value) > max_items:
        raise BadRequest(f"field {name!r} lists {len(value)} names, over {max_items}")
    names: list[str] = []
    for item in value:
        if not isinstance(item, str) or len(item) > max_len:
            raise BadRequest(f"field {name!r} must hold names of at most {max_len} characters")
        names.append(item)
    return names


def get_float(
    request: Mapping[str, Any], name: str, default: Any = _MISSING, low: float = 0.0, high: float = 1e6
) -> Any:
    """Field ``name`` as a finite number in ``[low, high]`` (or ``default`` when absent)."""
    value = _field(request, name, default)
    if value is default and name not in request:
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BadRequest(f"field {name!r} must be a number, not {type(value).__name__}")
    if not math.isfinite(value) or not low <= value <= high:
        raise BadRequest(f"field {name!r} = {value!r} is not in [{low:g}, {high:g}]")
    return float(value)


def get_int(request: Mapping[str, Any], name: str, default: Any = _MISSING, low: int = 0, high: int = 2**31) -> Any:
    """Field ``name`` as an integer in ``[low, high]`` (or ``default`` when absent)."""
    value = _field(request, name, default)
    if value is default and name not in request:
        return value
    if isinstance(value, bool) or not isinstance(value, int):
        raise BadRequest(f"field {name!r} must be an integer, not {type(value).__name__}")
    if not low <= value <= high:
        raise BadRequest(f"field {name!r} = {value} is not in [{low}, {high}]")
    return value


def get_bool(request: Mapping[str, Any], name: str, default: Any = _MISSING) -> Any:
    """Field ``name`` as a boolean (or ``default`` when absent)."""
    value = _field(request, name, default)
    if value is default and name not in request:
        return value
    if not isinstance(value, bool):
        raise BadRequest(f"field {name!r} must be true or false, not {type(value).__name__}")
    return value
