"""Plain Zenoh: components from liveliness tokens and key prefixes.

A plain Zenoh system says nothing of who publishes what, so the rule is about names:

1. Every liveliness token names a component, called after the token's last chunk
   (more chunks, from the end, when two tokens end alike: ``a/alive/x`` and
   ``b/alive/x`` give ``a.alive.x`` and ``b.alive.x``).
2. A key belongs to the token's component whose name is one of the key's chunks (the
   leftmost such chunk wins): ``demo/sensor/scan`` belongs to the component of
   ``demo/alive/sensor``.
3. Any other key belongs to the component named after its first chunk below the common
   prefix of all keys and tokens (the prefix never takes a key's last two chunks, so
   each key keeps one chunk for its owner and one for itself): ``robot/motion/delta``
   and ``robot/vision/objects`` give components ``motion`` and ``vision``.

A key's connection is named after its chunks below the common prefix
(``sensor.scan``).  Calls are seen by their announcements on ``<key>/@trace``
(docs/observers.md, the ``calls`` kind) and placed by the same rule.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

from mbd.observers.discover.names import shortest_unique_suffixes
from mbd.observers.discover.system import Participant, Seen, Topic

if TYPE_CHECKING:  # pragma: no cover
    from mbd.observers.discover.watch import Watched

__all__ = ["chunks", "common_prefix", "plain_participants", "seen_of"]


def chunks(key: str) -> tuple[str, ...]:
    """The chunks of a key expression."""
    return tuple(c for c in key.split("/") if c)


def common_prefix(paths: Sequence[tuple[str, ...]]) -> tuple[str, ...]:
    """The longest chunk prefix every path shares."""
    if not paths:
        return ()
    first = paths[0]
    n = 0
    while n < len(first) and all(len(p) > n and p[n] == first[n] for p in paths):
        n += 1
    return first[:n]


def plain_participants(
    tokens: Sequence[str], topics: Mapping[str, Topic]
) -> tuple[list[Participant], dict[str, tuple[str, ...]]]:
    """The participants of a plain Zenoh system, and each topic's chunks below the
    common prefix (from which its connection is named).

    ``tokens`` are the liveliness tokens alive at the end of the watch; ``topics`` the
    keys seen, by id (the key; for a call, the queryable's key).
    """
    token_paths = sorted({chunks(t) for t in tokens if chunks(t)})
    key_paths = {topic_id: chunks(topic_id) for topic_id in topics if chunks(topic_id)}
    prefix = common_prefix([*token_paths, *key_paths.values()])
    if key_paths:
        shortest = min(len(p) for p in key_paths.values())
        prefix = prefix[: max(0, min(len(prefix), shortest - 2 if shortest >= 2 else shortest - 1))]
    elif token_paths:
        prefix = prefix[: max(0, min(len(p) for p in token_paths) - 1)]

    labels = shortest_unique_suffixes(token_paths)
    by_name: dict[str, str] = {}  # label (its chunks joined by '/') -> token key
    for path, label in zip(token_paths, labels):
        by_name["/".join(label)] = "/".join(path)
    single = {label[-1]: "/".join(label) for label in labels if len(label) == 1}

    owned: dict[str, list[str]] = {label: [] for label in by_name}
    for topic_id, path in sorted(key_paths.items()):
        owner = next((single[c] for c in path if c in single), None)
        if owner is None:
            owner = (path[len(prefix) :] or path[-1:])[0]
            owned.setdefault(owner, [])
        owned[owner].append(topic_id)

    participants = [
        Participant(label=label, token=by_name.get(label), publishes=tuple(ids)) for label, ids in sorted(owned.items())
    ]
    naming = {topic_id: path[len(prefix) :] or path[-1:] for topic_id, path in key_paths.items()}
    return participants, naming


def seen_of(watched: Watched, endpoint: str, duration: float) -> tuple[Seen, dict[str, tuple[str, ...]]]:
    """What a plain watch (:func:`mbd.observers.discover.watch.watch`) saw, as participants
    and topics, with each topic's chunks to name its connection after."""
    topics: dict[str, Topic] = {}
    for key, times in watched.arrivals.items():
        topics[key] = Topic(id=key, kind="event", key=key, arrivals=tuple(times))
    for key, times in watched.calls.items():
        if key not in topics:
            topics[key] = Topic(id=key, kind="call", key=key, arrivals=tuple(times))
    participants, below = plain_participants(sorted(watched.alive), topics)
    notes = tuple(f"token {t} vanished during the watch" for t in sorted(watched.vanished))
    if watched.dropped_keys:
        notes += (f"{watched.dropped_keys} keys beyond the first {len(topics)} were not recorded",)
    return Seen(tuple(participants), topics, endpoint, duration, None, notes), below
