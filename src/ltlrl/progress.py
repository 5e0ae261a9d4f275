"""One status line on stderr for the long silent phases of the command line.

Shown only when stderr is a terminal (never in a log file: nothing at all is written when
it is redirected) and not ``--quiet``: ``ltlrl: building the product... 12 s``,
rewritten in place, cleared when the command moves on.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


class Status:
    """``status.phase("building the product")`` starts a phase (the line shows it and
    its elapsed seconds, refreshed about once a second by a background thread);
    ``status.clear()`` (or leaving the ``with`` block) erases the line."""

    def __init__(self, enabled: bool = True, stream: TextIO | None = None, prefix: str = "ltlrl: "):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(enabled) and _is_terminal(self.stream)
        self.prefix = prefix
        self._text = ""
        self._start = 0.0
        self._width = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def phase(self, text: str) -> None:
        if not self.enabled:
            return
        with self._lock:
            self._text, self._start = text, time.monotonic()
            self._draw()
        if self._thread is None:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()

    def clear(self) -> None:
        if not self.enabled:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self._stop.clear()
        with self._lock:
            if self._width:
                self.stream.write("\r" + " " * self._width + "\r")
                self.stream.flush()
            self._text, self._width = "", 0

    def _draw(self) -> None:
        seconds = time.monotonic() - self._start
        line = f"{self.prefix}{self._text}... {seconds:.0f} s"
        pad = max(0, self._width - len(line))
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._width = len(line)

    def _tick(self) -> None:
        while not self._stop.wait(1.0):
            with self._lock:
                if self._text:
                    self._draw()

    def __enter__(self) -> Status:
        return self

    def __exit__(self, *exc) -> None:
        self.clear()


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
