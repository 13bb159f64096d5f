"""A small progress bar on stderr (quiet when stderr is not a terminal, or when asked)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress("excite") as bar: bar(0.5)`` draws ``excite [#####     ]  50 %``."""

    def __init__(self, label: str, *, enabled: bool | None = None, width: int = 30) -> None:
        self.label = label
        self.width = width
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._start = time.perf_counter()
        self._last = -1

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        pct = int(100 * min(max(fraction, 0.0), 1.0))
        if pct == self._last:
            return
        self._last = pct
        filled = int(self.width * pct / 100)
        elapsed = time.perf_counter() - self._start
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{' ' * (self.width - filled)}] "
                         f"{pct:3d} %  {elapsed:5.1f} s")
        sys.stderr.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled and self._last >= 0:
            sys.stderr.write("\n")
            sys.stderr.flush()
