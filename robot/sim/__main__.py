"""``python -m robot.sim``: run the simulator process."""

import sys

from robot.sim.server import main

sys.exit(main())
