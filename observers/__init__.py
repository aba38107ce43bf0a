"""Observers: what turns a running system into observations (seed Section 6.3).

Declared in the model file as ``<observer kind="..."/>`` elements (docs/observers.md).
The base class is :mod:`observers.observer`; one module per stock kind
(:mod:`~observers.periodic`, :mod:`~observers.conditional`,
:mod:`~observers.processes`, :mod:`~observers.calls`, :mod:`~observers.liveliness`,
:mod:`~observers.value`, :mod:`~observers.can`, :mod:`~observers.resources`);
:mod:`observers.hysteresis` grounds predicates (seed Chapter 5);
:mod:`observers.registry` finds kinds through the entry-point group
``mbd.observers``; :mod:`observers.monitor` owns and evaluates the observers of a
model; :mod:`observers.cli` is ``mbd observe``; :mod:`observers.session` holds the
Zenoh helpers everything shares.

Nothing is imported here, so that ``import observers.session`` (which every robot
service does) stays cheap.
"""

__all__: list[str] = []
