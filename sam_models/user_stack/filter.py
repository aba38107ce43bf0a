"""A stand-in filter: wakes five times a second and would smooth the sensor's readings."""

import time

while True:
    time.sleep(0.2)
