"""Small child programs the process tests run with ``sys.executable``."""

SLEEPER = """
import time
time.sleep(600)
"""

EXITS_AT_ONCE = """
import sys
sys.exit(3)
"""

# Ignores SIGTERM; creates the file argv[1] once it does (its readiness).
IGNORES_SIGTERM = """
import pathlib, signal, sys, time
signal.signal(signal.SIGTERM, signal.SIG_IGN)
pathlib.Path(sys.argv[1]).write_text("ignoring")
time.sleep(600)
"""

# Forks two children: one stays in the group, one leaves it with setsid; writes their pids.
WITH_CHILDREN = """
import os, subprocess, sys, time
pidfile = sys.argv[1]
sleeper = [sys.executable, "-c", "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(600)"]
kids = [subprocess.Popen(sleeper), subprocess.Popen(sleeper, start_new_session=True)]
tmp = pidfile + ".tmp"
with open(tmp, "w") as f:
    f.write(" ".join(str(k.pid) for k in kids))
os.replace(tmp, pidfile)
time.sleep(600)
"""

# Appends "NAME START_TIME" to a file when it starts (for start-order checks).
RECORDS_START = """
import sys, time
with open(sys.argv[1], "a") as f:
    f.write(sys.argv[2] + " " + repr(time.monotonic()) + "\\n")
time.sleep(600)
"""

# Creates a file after a while: readiness by command probe.
READY_LATER = """
import pathlib, sys, time
time.sleep(float(sys.argv[2]))
pathlib.Path(sys.argv[1]).write_text("up")
time.sleep(600)
"""

# On SIGTERM appends "term <name> <time>" to argv[1], waits argv[3] seconds, appends "exit <name> <time>", exits.
LINGERS_AFTER_SIGTERM = """
import signal, sys, time
log, name, linger = sys.argv[1], sys.argv[2], float(sys.argv[3])
def ended(*_):
    with open(log, "a") as handle:
        handle.write(f"term {name} {time.time()}\\n")
    time.sleep(linger)
    with open(log, "a") as handle:
        handle.write(f"exit {name} {time.time()}\\n")
    sys.exit(0)
signal.signal(signal.SIGTERM, ended)
time.sleep(600)
"""
