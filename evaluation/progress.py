"""Progress of a long command: a bar with an ETA on a terminal, plain lines otherwise.

``Progress(total, "label")``, then ``update(done, note)`` as work gets done and ``close()``. On a
terminal the bar is redrawn on one line (at most 10 times a second); when the stream is not a
terminal (CI, a log file) a plain line is written every ``every`` seconds and at the end, so logs
stay short and still show that the command is alive.
"""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

WIDTH = 24


def clock(seconds: float) -> str:
    """``1:02:03`` / ``2:03`` of a duration; ``--:--`` when not known."""
    if not math.isfinite(seconds) or seconds < 0:
        return "--:--"
    s = int(round(seconds))
    h, m = divmod(s // 60, 60)
    return f"{h}:{m:02d}:{s % 60:02d}" if h else f"{m}:{s % 60:02d}"


class Progress:
    def __init__(self, total: float, label: str, unit: str = "", stream: TextIO | None = None,
                 every: float = 30.0, tty: bool | None = None):
        self.total, self.label, self.unit = float(total), label, unit
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.every = every
        self.t0 = time.monotonic()
        self.done, self.note = 0.0, ""
        self.base: float | None = None
        """The progress at the first update (a resumed batch's cases done before): not in the pace."""
        self._drawn = -math.inf      # when the bar was last drawn (terminal) or a line written (plain)
        self._closed = False
        self._last = ""

    def eta(self) -> float:
        """Seconds left at the average pace since the first update; inf before any progress."""
        elapsed = time.monotonic() - self.t0
        made = self.done - (self.base or 0.0)
        if made <= 0 or self.total <= 0:
            return 0.0 if self.done >= self.total > 0 else math.inf
        return elapsed * max(0.0, self.total - self.done) / made

    def line(self) -> str:
        frac = min(1.0, self.done / self.total) if self.total > 0 else 1.0
        count = (f"{self.done:g}/{self.total:g}{self.unit}" if float(self.done).is_integer() and
                 float(self.total).is_integer() else f"{self.done:.1f}/{self.total:.1f}{self.unit}")
        text = (f"{self.label}: {count} ({100 * frac:3.0f} %), {clock(time.monotonic() - self.t0)} elapsed, "
                f"ETA {clock(self.eta())}")
        if self.tty:
            filled = int(round(WIDTH * frac))
            text = f"{self.label}: [{'#' * filled}{'.' * (WIDTH - filled)}] " + text[len(self.label) + 2:]
        return text + (f"  {self.note}" if self.note else "")

    def update(self, done: float, note: str = "") -> None:
        if self.base is None:
            self.base = float(done)
        self.done, self.note = float(done), note
        now = time.monotonic()
        if self.tty:
            if now - self._drawn >= 0.1 or self.done >= self.total:
                self._drawn = now
                self.stream.write("\r" + self.line() + "\x1b[K")
                self.stream.flush()
        elif now - self._drawn >= self.every:
            self._drawn = now
            self._plain(self.line())

    def write(self, text: str) -> None:
        """A line of its own above the bar (a finished case, a warning)."""
        if self.tty:
            self.stream.write("\r\x1b[K" + text + "\n" + self.line() + "\x1b[K")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K\n")
            self.stream.flush()
        elif self.line() != self._last:
            self._plain(self.line())

    def _plain(self, text: str) -> None:
        self._last = text
        self.stream.write(text + "\n")
        self.stream.flush()
