"""Progress on stderr with an ETA (``tqdm``), quiet when stderr is not a terminal or when
asked (``-q``: :func:`set_quiet`).

``with Progress("excite") as bar: bar(0.5)`` — the callable takes the fraction done, which
is what the long loops of the package report (a run's clock over its time limit, the
runs of a sweep, the scans of a log).
"""

from __future__ import annotations

import sys

_state = {"quiet": False}

#: steps of the bar: a fraction is shown to 0.1 %
_STEPS = 1000


def set_quiet(quiet: bool) -> None:
    """No progress anywhere in this process (the CLI's ``-q/--quiet``)."""
    _state["quiet"] = bool(quiet)


def quiet() -> bool:
    """Whether :func:`set_quiet` asked for silence."""
    return _state["quiet"]


class Progress:
    """A bar labelled ``label``; call it with the fraction done (0…1).

    Args:
        enabled: True/False to force; None (default): on when stderr is a terminal and
            :func:`set_quiet` has not asked for silence.
    """

    def __init__(self, label: str, *, enabled: bool | None = None) -> None:
        self.label = label
        if enabled is None:
            enabled = not _state["quiet"] and _isatty(sys.stderr)
        self.enabled = bool(enabled)
        self._bar = None
        if self.enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=_STEPS, desc=label, file=sys.stderr, leave=True,
                             dynamic_ncols=True, mininterval=0.2,
                             bar_format="{desc} {bar} {percentage:3.0f} % "
                                        "[{elapsed} elapsed, {remaining} left]")

    def __call__(self, fraction: float) -> None:
        if self._bar is None:
            return
        n = int(_STEPS * min(max(float(fraction), 0.0), 1.0))
        if n > self._bar.n:
            self._bar.update(n - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
