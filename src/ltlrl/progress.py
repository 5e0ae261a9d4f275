"""Progress on stderr: one status line for the long silent phases, and the learning bar.

Modes (``ltlrl learn --progress``; the other verbs use ``"terminal"``):

* ``"terminal"``: only when stderr is a terminal: ``ltlrl: building the product... 12 s``,
  rewritten in place and cleared when the command moves on; while learning, a tqdm bar
  named by the learner's stage. Nothing at all reaches a redirected stderr.
* ``"auto"`` (``ltlrl learn``'s default): ``"terminal"`` on a terminal, else ``"plain"``
  once the command has run for :data:`AUTO_QUIET` seconds (a short command stays silent;
  a long one in a log says what it does).
* ``"plain"``: plain lines for logs: a line when the phase or the learner's stage
  changes, and one every :data:`PLAIN_EVERY` seconds.
* ``"off"`` (``--quiet``): nothing.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, TextIO

MODES = ("auto", "terminal", "plain", "off")
#: Seconds between two plain lines of the same phase or stage.
PLAIN_EVERY = 5.0
#: In ``"auto"`` mode off a terminal: plain lines only after this many seconds.
AUTO_QUIET = 10.0


def format_rate(per_second: float, unit: str = "steps") -> str:
    """``31 k steps/s``, ``2.4 M steps/s``, ``950 steps/s``: three significant digits
    at most, at any rate."""
    x, prefix = float(per_second), ""
    for scale, name in ((1e9, "G "), (1e6, "M "), (1e3, "k ")):
        if x >= scale:
            x, prefix = x / scale, name
            break
    if prefix:
        digits = 2 if x < 10 else 1 if x < 100 else 0
    else:
        digits = 1 if 0 < x < 10 else 0
    return f"{x:.{digits}f} {prefix}{unit}/s"


class Status:
    """``status.phase("building the product")`` starts a phase; ``status.progress(p)``
    shows a :class:`~ltlrl.learning.loop.Progress` of the learning; ``status.clear()``
    (or leaving the ``with`` block) ends the line or the bar. ``mode``: the module
    docstring's; ``enabled=False`` is ``"off"``."""

    def __init__(
        self,
        enabled: bool = True,
        stream: TextIO | None = None,
        prefix: str = "ltlrl: ",
        mode: str = "terminal",
        every: float = PLAIN_EVERY,
    ):
        if mode not in MODES:
            raise ValueError(f"progress mode {mode!r}: one of {', '.join(MODES)}")
        self.stream = sys.stderr if stream is None else stream
        tty = _is_terminal(self.stream)
        on = bool(enabled) and mode != "off"
        self.live = on and tty and mode in ("terminal", "auto")  # rewritten in place
        self.plain = on and not self.live and mode in ("plain", "auto")
        self.enabled = self.live or self.plain
        self.quiet_until = time.monotonic() + (AUTO_QUIET if mode == "auto" else 0.0)
        self.every = float(every)
        self.prefix = prefix
        self._text = ""
        self._key = ""  # what a plain line is about (the phase, or the learner's stage)
        self._printed_key: str | None = None
        self._printed_at = 0.0
        self._start = 0.0
        self._width = 0
        self._bar: Any = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- phases ----------------------------------------------------------------------
    def phase(self, text: str) -> None:
        if not self.enabled:
            return
        with self._lock:
            self._close_bar()
            self._text, self._key, self._start = text, text, time.monotonic()
            if self.live:
                self._draw()
        self._start_ticker()

    def clear(self) -> None:
        if not self.enabled:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self._stop.clear()
        with self._lock:
            self._close_bar()
            if self.live and self._width:
                self.stream.write("\r" + " " * self._width + "\r")
                self.stream.flush()
            self._text, self._key, self._width = "", "", 0

    # -- learning --------------------------------------------------------------------
    def progress(self, p) -> None:
        """Show the learning's progress ``p`` (:class:`~ltlrl.learning.loop.Progress`):
        its stage and what decides when the stage ends; steps, rate and seconds."""
        if not self.enabled:
            return
        stage = p.stage or "learning"
        if stage == "done":  # a staged learner's end: its certificate is computed next
            if self.live and self._bar is not None:
                self._bar_update(p, stage)  # the bar's last line: how it ended
            self.phase("certifying the final plan from the learner's own samples")
            return
        if self.live:
            self._bar_update(p, stage)
            return
        with self._lock:
            done = "" if p.stage_total is None else f"episode {p.stage_done:,} of {p.stage_total:,}"
            what = ", ".join(x for x in (done, p.detail) if x)
            self._text = (
                f"{stage}: {what}; " if what else f"{stage}; "
            ) + f"{p.steps:,} steps ({format_rate(p.steps_per_second)}), {p.seconds:.0f} s"
            self._key = stage
            self._plain_tick(time.monotonic(), force=False)
        self._start_ticker()

    def _bar_update(self, p, stage: str) -> None:
        with self._lock:
            if self._bar is None or getattr(self._bar, "ltlrl_counted", None) != (
                p.stage_total is None
            ):
                self._close_bar()
                if self._width:  # the phase line gives way to the bar
                    self.stream.write("\r" + " " * self._width + "\r")
                    self._width = 0
                self._text = ""
                from tqdm import tqdm

                counted = p.stage_total is None  # no total: a counter of steps, no ETA
                self._bar = tqdm(
                    total=p.stage_total,
                    unit="step" if counted else "ep",
                    unit_scale=counted,
                    file=self.stream,
                    dynamic_ncols=True,
                    leave=True,
                )
                self._bar.ltlrl_counted = counted
            bar = self._bar
            bar.set_description_str(stage, refresh=False)
            if p.stage_total is None:
                bar.n = p.steps
                bar.set_postfix_str(p.detail, refresh=False)
            else:
                bar.total, bar.n = p.stage_total, p.stage_done
                bar.set_postfix_str(f"{p.detail}, {format_rate(p.steps_per_second)}", refresh=False)
            bar.refresh()

    def _close_bar(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    # -- drawing ---------------------------------------------------------------------
    def _draw(self) -> None:
        seconds = time.monotonic() - self._start
        line = f"{self.prefix}{self._text}... {seconds:.0f} s"
        pad = max(0, self._width - len(line))
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._width = len(line)

    def _plain_tick(self, now: float, force: bool) -> None:
        """Write a plain line if one is due (lock held): a new phase or stage, or
        ``every`` seconds since the last line."""
        if not self._text or now < self.quiet_until:
            return
        if self._key != self._printed_key or now - self._printed_at >= self.every or force:
            text = self._text
            if self._key == self._text:  # a phase: with its elapsed seconds
                text = f"{text}... {now - self._start:.0f} s"
            self.stream.write(f"{self.prefix}{text}\n")
            self.stream.flush()
            self._printed_key, self._printed_at = self._key, now

    def _start_ticker(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()

    def _tick(self) -> None:
        while not self._stop.wait(1.0 if self.live else 0.5):
            with self._lock:
                if self.live and self._text and self._bar is None:
                    self._draw()
                elif self.plain:
                    self._plain_tick(time.monotonic(), force=False)

    def __enter__(self) -> Status:
        return self

    def __exit__(self, *exc) -> None:
        self.clear()


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
