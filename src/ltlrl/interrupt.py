"""Ctrl-C held back while code that must not be cut runs, and never lost in a callback.

A ``KeyboardInterrupt`` raised by Python's SIGINT handler lands wherever the interpreter
happens to be. Two places must not be cut: the glue numba runs between a compiled
kernel and a Python callback (object mode: an exception raised there is left set while
the kernel carries on, and surfaces later as ``SystemError: ... returned a result with
an exception set``), and the renames that put a finished run in place. Inside
:func:`deferred` a Ctrl-C is only noted; it is raised when the block ends, so the
kernel returns at an episode boundary and the run folder is either before or after.

A Ctrl-C can also land in a callback that C code makes into Python and that cannot pass
an exception on (llvmlite's ctypes callbacks while numba compiles): Python then prints
"Exception ignored ..." with a traceback and carries on as if nothing happened. Inside
:func:`redelivered` such a Ctrl-C is delivered again to the main thread a moment later
(from a timer thread, once the callback has returned), silently. A Ctrl-C that cuts an
llvmlite object's constructor short leaves an object whose ``__del__`` fails with an
``AttributeError`` when it is collected, possibly after the run has ended: that failure is
a consequence of the Ctrl-C already reported, and is dropped too. So is any error that
escapes the block after a Ctrl-C was swallowed and before it was delivered again: numba,
cut in the middle of a compile, fails on its own half-built state (``RuntimeError: no
compiled object yet for <Library ...>``); the Ctrl-C came first, and is what is raised.

Such a half-built compiler state can also crash the interpreter's own teardown (a
segmentation fault after "ltlrl: interrupted"): :func:`exit_status` ends an interrupted
process at once instead, once its output is flushed.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any


@contextmanager
def deferred() -> Iterator[None]:
    """Hold a SIGINT that arrives inside the block until the block ends, then hand it to
    the handler that was in place (``KeyboardInterrupt`` by default). Outside the main
    thread (no signal handler can be set there) the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[tuple[int, FrameType | None]] = []

    def note(signum: int, frame: FrameType | None) -> None:
        caught.append((signum, frame))

    try:
        before = signal.signal(signal.SIGINT, note)
    except ValueError:  # no signal handling here (an embedded interpreter)
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)
        if caught:
            if callable(before):
                before(*caught[0])
            elif before != signal.SIG_IGN:
                raise KeyboardInterrupt


#: Seconds after which a swallowed Ctrl-C is delivered again (the hook has long returned).
_REDELIVER_AFTER = 0.05


@contextmanager
def redelivered() -> Iterator[None]:
    """Deliver a Ctrl-C swallowed by a callback from C code (module docstring) again,
    instead of printing it, for the block."""
    before = sys.unraisablehook
    timers: list[threading.Timer] = []  # one per swallowed Ctrl-C
    fired = [0]  # how many of them delivered theirs

    def deliver() -> None:
        fired[0] += 1
        signal.pthread_kill(threading.main_thread().ident or 0, signal.SIGINT)

    def hook(unraisable: Any) -> None:
        if _half_built(unraisable):
            return
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            # Not from here: interrupting the main thread from inside the hook raises the
            # KeyboardInterrupt in the hook itself (Python checks for signals right after
            # the call), which Python then prints as "Exception ignored". A timer thread
            # delivers it once the hook has returned; should it land in a callback again,
            # this hook sends it on again.
            timer = threading.Timer(_REDELIVER_AFTER, deliver)
            timer.daemon = True
            timers.append(timer)
            timer.start()
        else:
            before(unraisable)

    sys.unraisablehook = hook
    interrupted = False
    try:
        yield
    except KeyboardInterrupt:
        interrupted = True
        raise
    except Exception as exc:
        if not timers:
            raise
        interrupted = True  # a consequence of the Ctrl-C (module docstring)
        raise KeyboardInterrupt from exc
    finally:
        for timer in timers:  # none fires once the block is over
            timer.cancel()
        sys.unraisablehook = _dropping_half_built(before) if interrupted or timers else before
    if len(timers) > fired[0]:  # swallowed as the block ended, not delivered yet (one
        raise KeyboardInterrupt  # delivered was raised in the block, and handled there)


def _half_built(unraisable: Any) -> bool:
    """An llvmlite object's ``__del__`` failing on an attribute its constructor, cut short
    by a Ctrl-C, never set."""
    where = getattr(unraisable.object, "__module__", None) or ""
    return isinstance(unraisable.exc_value, AttributeError) and where.startswith("llvmlite")


def _dropping_half_built(before: Any) -> Any:
    """The hook ``before``, except for the failures :func:`_half_built` recognises (kept
    for the rest of the process: the objects may be collected at exit)."""

    def hook(unraisable: Any) -> None:
        if not _half_built(unraisable):
            before(unraisable)

    return hook


#: The exit status of a process that a Ctrl-C ended (128 + SIGINT, as a shell shows it).
INTERRUPTED = 130


def exit_status(status: int) -> None:
    """End the process with ``status``; after a Ctrl-C (:data:`INTERRUPTED`) at once,
    skipping the interpreter's teardown (module docstring). Everything ltlrl writes is in
    place by then (atomic renames); the standard streams are flushed here."""
    if status != INTERRUPTED:
        sys.exit(status)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # closed or broken: nothing more can be said
            pass
    os._exit(status)
