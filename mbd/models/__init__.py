"""Models: the data model of a system description, its reader and its compiler.

:mod:`~mbd.models.model` holds the dataclasses (components, connections,
dependencies, declarations); :mod:`~mbd.models.reader` reads and checks model
files; :mod:`~mbd.models.attributes` reads declaration attributes;
:mod:`~mbd.models.dependencies` is the dependency graph;
:mod:`~mbd.models.compiler` turns a model into clauses (seed Section 6.2),
:mod:`~mbd.models.gates` encodes gates under the weak fault model;
:mod:`~mbd.models.observations` reads observation files;
:mod:`~mbd.models.bench` reads ISCAS-85 ``.bench`` netlists and :mod:`~mbd.models.dxc`
DX Competition system catalogs and ``.scn`` scenarios;
:mod:`~mbd.models.generate` makes synthetic models for benchmarks.
"""
