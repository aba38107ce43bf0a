"""Observers: what turns a running system into observations (seed Section 6.3).

Declared in the model file as ``<observer kind="..."/>`` elements (docs/observers.md).
The base class is :mod:`mbd.observers.observer`; one module per stock kind
(:mod:`~mbd.observers.periodic`, :mod:`~mbd.observers.conditional`,
:mod:`~mbd.observers.processes`, :mod:`~mbd.observers.calls`, :mod:`~mbd.observers.liveliness`,
:mod:`~mbd.observers.value`, :mod:`~mbd.observers.can`, :mod:`~mbd.observers.resources`);
:mod:`mbd.observers.hysteresis` grounds predicates (seed Chapter 5);
:mod:`mbd.observers.registry` finds kinds through the entry-point group
``mbd.observers``; :mod:`mbd.observers.monitor` owns and evaluates the observers of a
model; :mod:`mbd.observers.cli` is ``mbd observe``; :mod:`mbd.observers.session` holds the
Zenoh helpers everything shares.

Nothing is imported here, so that ``import mbd.observers.session`` (which every robot
service does) stays cheap.
"""

__all__: list[str] = []
