"""Progress of a sweep on stderr."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A progress line on stderr about every ``interval`` seconds once a sweep runs that long."""

    def __init__(self, total: int, done: int, enabled: bool, interval: float = 1.0, stream=None):
        self.total, self.done, self.start_done = total, done, done
        self.enabled, self.interval = enabled, interval
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = self.last = time.monotonic()
        self.printed = False

    def _line(self, now: float) -> str:
        el = max(now - self.t0, 1e-9)
        rate = (self.done - self.start_done) / el
        left = ""
        if rate > 0 and self.done < self.total:
            left = f", ~{(self.total - self.done) / rate:.0f} s left"
        return (f"sweep: {self.done}/{self.total} points ({100.0 * self.done / self.total:.0f}%), "
                f"{rate:.3g} points/s{left}")

    def update(self, n: int) -> None:
        self.done += n
        now = time.monotonic()
        if self.enabled and now - self.last >= self.interval:
            self.last = now
            self.printed = True
            tty = getattr(self.stream, "isatty", lambda: False)()
            self.stream.write(("\r" if tty else "") + self._line(now) + ("" if tty else "\n"))
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.printed:
            tty = getattr(self.stream, "isatty", lambda: False)()
            self.stream.write(("\r" if tty else "") + self._line(time.monotonic()) + "\n")
            self.stream.flush()
