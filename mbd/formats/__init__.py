"""Readers of the benchmark file formats, and the file and XML helpers every reader uses.

:mod:`~mbd.models.bench` reads ISCAS-85 ``.bench`` netlists, :mod:`~mbd.models.dxc`
DX Competition system catalogs and ``.scn`` scenarios; :mod:`~mbd.formats.files`
opens plain, ``.gz`` and ``.xz`` files, :mod:`~mbd.formats.safe_xml` parses XML
without DTDs, entities or network access.
"""
