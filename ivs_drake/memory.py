"""Giving freed memory back to the system between the steps of a command.

A rendered run holds its renderer, then draws its figures: glibc keeps the heap a finished
step freed, so that the process's peak (what ``/usr/bin/time`` reports) counts the next
step on top of it unless the heap is trimmed in between.
"""

from __future__ import annotations

import ctypes
import gc


def release_free_memory() -> None:
    """Collect unreachable objects and give the heap that is free back to the system
    (glibc's malloc_trim; nothing elsewhere), so that what comes next is not counted on
    top of memory a finished step has released but the allocator still holds."""
    gc.collect()
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (AttributeError, OSError):  # not glibc
        pass
