"""Give the memory freed while starting, and while running, back to the system (a long-lived supervisor).

Reading the model, compiling the theory and importing leave freed blocks in the C
heap that the allocator keeps; glibc's ``malloc_trim(0)`` returns them (about 1 MB of
the supervisor's resident memory).  The first pictures, diagnoses and Zenoh's own
start leave as much again in the first seconds of the run, and a long run frees and
allocates on: the supervisor's status thread trims the heap again every
:data:`HEAP_TRIM_PERIOD` seconds (a walk of the heap, well under a millisecond here).
Elsewhere than glibc it does nothing.
"""

from __future__ import annotations

import gc

__all__ = ["release_free_memory", "trim_heap", "HEAP_TRIM_PERIOD"]

#: Seconds between two trims of the C heap while the supervisor runs (the first one after as long).
HEAP_TRIM_PERIOD = 10.0


def release_free_memory() -> bool:
    """Collect garbage and trim the C heap; True when the heap was trimmed."""
    gc.collect()
    return trim_heap()


def trim_heap() -> bool:
    """Return the C heap's free pages to the system (glibc's ``malloc_trim(0)``); True when it did."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.malloc_trim(0))
    except (OSError, AttributeError):
        return False
