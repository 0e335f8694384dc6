"""The progress line of a campaign: cases done, failures, throughput, ETA.

On a terminal one line redrawn in place (at most 4 times a second); otherwise a line
every `interval` seconds (logs stay short). Throughput counts the cases finished in
this session only (a resumed campaign's earlier cases are not fast cases).
"""
from __future__ import annotations

import sys
import time

BAR = 24


class Progress:
    def __init__(self, total: int, already: int, already_failed: int = 0, stream=None,
                 interval: float = 5.0):
        self.total, self.done, self.failed = total, already, already_failed
        self.session, self.lost = 0, 0
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = 0.25 if self.tty else interval
        self.t0 = time.perf_counter()
        self._last = 0.0

    def rate(self) -> float:
        dt = time.perf_counter() - self.t0
        return self.session / dt if dt > 0 else 0.0

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(round(BAR * frac)) + "-" * (BAR - int(round(BAR * frac)))
        rate = self.rate()
        left = self.total - self.done
        eta = f"{left / rate:.0f} s" if rate > 0 else "?"
        lost = f", {self.lost} lost" if self.lost else ""
        return (f"campaign [{bar}] {self.done}/{self.total} cases, {self.failed} failed{lost}, "
                f"{rate:.2f} cases/s, ETA {eta}")

    def update(self, passed: bool | None, force: bool = False) -> None:
        if passed is None:
            self.lost += 1
        else:
            self.done += 1
            self.session += 1
            self.failed += 0 if passed else 1
        now = time.perf_counter()
        if force or now - self._last >= self.interval:
            self._last = now
            self.show()

    def show(self) -> None:
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
        else:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def finish(self) -> None:
        self.show()
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
