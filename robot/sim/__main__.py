"""``python -m mbd.robot.sim``: run the simulator process."""

import sys

from mbd.robot.sim.server import main

__all__: list[str] = []

sys.exit(main())
