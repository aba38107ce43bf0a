"""A stand-in sensor driver: prints a reading five times a second, forever."""

import math
import time

t = 0.0
while True:
    print(f"reading {math.sin(t):.3f}", flush=True)
    t += 0.2
    time.sleep(0.2)
