"""``python -m robot.sim``: run the simulator process."""

import sys

from robot.sim.server import main

__all__: list[str] = []

sys.exit(main())
