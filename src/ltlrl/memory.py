"""Freed memory handed back to the system between the stages of a large computation.

numpy's and numba's arrays come from the C library's allocator. glibc's serves an array of
a few MB from its heap once it has seen one freed (its mmap threshold grows with the
largest freed block, up to 32 MB), and the pages of freed arrays stay in the heap, counted
in the process's resident memory, until an allocation reuses them; a later array that does
not fit the holes takes fresh pages. On a large model the temporaries of one stage (the
PRISM explorer's hash table, the product's key map, a decomposition's work arrays) would
so add to the next stage's peak. :func:`release` returns the heap's free pages (glibc's
``malloc_trim``) at the end of such a stage; it costs a pass over the free lists and the
page faults of the memory used again, and changes no value.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable

__all__ = ["release"]


def _malloc_trim() -> Callable[[int], int] | None:
    try:  # the symbols the process has loaded: the C library's among them
        trim: Callable[[int], int] = ctypes.CDLL(None).malloc_trim
        return trim
    except (OSError, AttributeError, TypeError):  # not glibc (musl, macOS, Windows)
        return None


_TRIM = _malloc_trim()


def release() -> None:
    """Hand the allocator's free pages back to the system (a no-op without glibc)."""
    if _TRIM is not None:
        _TRIM(0)
