"""The file, number, JSON and XML helpers every reader uses (below the models: they know
nothing of a model; the benchmark formats' readers are :mod:`mbd.models.bench` and
:mod:`mbd.models.dxc`).

:mod:`~mbd.formats.files` opens plain, ``.gz`` and ``.xz`` files,
:mod:`~mbd.formats.safe_xml` parses XML without DTDs, entities or network access.
"""
