"""``python -m mbd`` runs the ``mbd`` command."""

import sys

from mbd.cli.main import main

sys.exit(main())
