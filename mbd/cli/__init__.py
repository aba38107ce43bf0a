"""The ``mbd`` command line: one module per command, and the entry point.

:mod:`~mbd.cli.main` builds the parser and loads the commands of other packages
from the ``mbd.commands`` entry points; ``diagnose``, ``compile``, ``validate``
and ``repair-plan`` are built in (docs/contracts.md section 4).
"""
