"""Give the memory freed while starting back to the system (a long-lived supervisor).

Reading the model, compiling the theory and importing leave freed blocks in the C
heap that the allocator keeps; glibc's ``malloc_trim(0)`` returns them (about 1 MB of
the supervisor's resident memory).  Elsewhere than glibc it does nothing.
"""

from __future__ import annotations

import gc

__all__ = ["release_free_memory"]


def release_free_memory() -> bool:
    """Collect garbage and trim the C heap; True when the heap was trimmed."""
    gc.collect()
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.malloc_trim(0))
    except (OSError, AttributeError):
        return False
