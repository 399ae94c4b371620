"""A text progress bar for long headless jobs (renders, reports)."""

from __future__ import annotations

import sys
import time


class Progress:
    """A one-line text progress bar on ``stream`` (stderr), redrawn at most 10 times a
    second on a terminal; on a pipe / file, a line at every 25%."""

    def __init__(self, total: int, label: str = "render", stream=None, width: int = 30, enabled: bool = True,
                 unit: str = "frames"):
        self.unit = unit
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = 0.0
        self._quarter = -1
        self.t0 = time.perf_counter()

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        frac = min(max(done / self.total, 0.0), 1.0)
        now = time.perf_counter()
        if self.tty:
            if now - self._last < 0.1 and done < self.total:
                return
            self._last = now
            fill = int(round(frac * self.width))
            bar = "#" * fill + "-" * (self.width - fill)
            el = now - self.t0
            rate = done / el if el > 0 else 0.0
            self.stream.write(
                f"\r{self.label} [{bar}] {100 * frac:5.1f}%  {done}/{self.total} {self.unit}  {rate:5.1f}/s"
            )
            self.stream.flush()
        else:
            q = int(frac * 4)
            if q > self._quarter:
                self._quarter = q
                self.stream.write(f"{self.label}: {done}/{self.total} {self.unit} ({100 * frac:.0f}%)\n")
                self.stream.flush()

    def finish(self, message: str = "") -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\n")
        if message:
            self.stream.write(message + "\n")
        self.stream.flush()


