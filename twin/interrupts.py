"""SIGINT, SIGTERM and SIGHUP handled alike: an exception that unwinds, and a record of it.

:func:`install` (the CLI calls it first thing) makes each of the three signals raise
:class:`Interrupted`, a :class:`KeyboardInterrupt`, in the main thread — so every
``except KeyboardInterrupt`` and every ``finally`` of the package (the atomic writer's temp
files, the sweep's pool, the meshcat server) does for ``timeout`` or ``docker stop`` what it
does for Ctrl-C — and remembers it: a library that swallows the exception (numba while it
saves its cache, casadi in a solve) cannot make the command carry on as if nothing had
happened, because :func:`pending` still says so and the atomic writer refuses to move a
file into place after it (:func:`raise_if_pending`).

Exit codes: 128 + the signal's number (130 SIGINT, 143 SIGTERM, 129 SIGHUP).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: the signals treated as "stop now, clean up"
SIGNALS = tuple(s for s in (getattr(signal, n, None) for n in ("SIGINT", "SIGTERM", "SIGHUP"))
                if s is not None)

_state = {"signum": None, "raise": True, "installed": False, "sealed": False,
          "previous_hook": sys.__unraisablehook__}


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread by SIGINT, SIGTERM or SIGHUP; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: how long a signal that landed inside a ctypes callback waits before it is delivered again
REDELIVERY_S = 0.05


def _in_ctypes_callback(frame) -> bool:
    """Whether the interrupted Python code is a callback that C code called through ctypes
    — in this package, llvmlite's object-cache hooks, which numba's compiler runs while it
    compiles or loads a kernel. An exception raised there cannot unwind: ctypes prints
    "Exception ignored on calling ctypes callback function" with its traceback and the C
    code carries on."""
    while frame is not None:
        if "llvmlite" in frame.f_code.co_filename:
            return True
        frame = frame.f_back
    return False


def _redeliver(signum: int) -> None:
    import os

    if not _state["sealed"]:
        os.kill(os.getpid(), signum)


def _redeliver_later(signum: int) -> None:
    """The same signal again in :data:`REDELIVERY_S` s (from a daemon timer thread)."""
    t = threading.Timer(REDELIVERY_S, _redeliver, (signum,))
    t.daemon = True
    t.start()


def _handler(signum: int, frame) -> None:
    if _state["sealed"]:
        return
    _state["signum"] = signum
    if not _state["raise"]:
        return
    if _in_ctypes_callback(frame):
        _redeliver_later(signum)  # not here: again until it lands where it can unwind
        return
    raise Interrupted(signum)


def _unraisable(unraisable) -> None:
    """``sys.unraisablehook`` while installed: an :class:`Interrupted` raised where Python
    cannot propagate it — a weakref callback (importlib's module-lock ``cb`` when the
    signal lands during an import), a ``__del__``, a ctypes callback the frame test missed
    — would be printed as "Exception ignored in …" with its traceback and lost. Here it is
    silent, and the same signal comes again in a moment, where it can unwind. Anything else
    goes to the hook that was there before."""
    if isinstance(unraisable.exc_value, Interrupted):
        _redeliver_later(unraisable.exc_value.signum)
        return
    _state["previous_hook"](unraisable)


def install() -> None:
    """Make SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` (main thread only).

    A signal that was ignored when the process started (``nohup``, a background job's
    SIGINT) stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    for s in SIGNALS:
        if signal.getsignal(s) is signal.SIG_IGN:
            continue
        signal.signal(s, _handler)
    if sys.unraisablehook is not _unraisable:
        _state["previous_hook"] = sys.unraisablehook
        sys.unraisablehook = _unraisable
    _state["installed"] = True


def installed() -> bool:
    """Whether :func:`install` has run in this process."""
    return bool(_state["installed"])


def pending() -> int | None:
    """The signal received since the start (or the last :func:`acknowledge`), or None."""
    return _state["signum"]


def acknowledge() -> int | None:
    """Forget the signal received (its work was stopped and reported); returns it."""
    signum, _state["signum"] = _state["signum"], None
    return signum


def raise_if_pending() -> None:
    """Raise :class:`Interrupted` if a signal came in that nobody has acknowledged."""
    if _state["signum"] is not None:
        raise Interrupted(_state["signum"])


def seal() -> None:
    """From now on signals are ignored: the command has decided its outcome (its outputs
    are being moved into place), and a signal now must not change the exit code or leave
    half of it done."""
    _state["sealed"] = True


def ignore_from_now_on() -> None:
    """SIG_IGN for the three signals (the program's last step: the interpreter's own
    shutdown would otherwise restore SIG_DFL and die of a late Ctrl-C)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)


def defer() -> None:
    """From now on a signal is noted (:func:`pending`) but raises nothing, until
    :func:`reset`."""
    _state["raise"] = False


def reset() -> None:
    """Forget any signal, raise again on the next one, unseal (between two in-process runs
    of the CLI)."""
    _state.update(signum=None, sealed=False, **{"raise": True})


def exit_code(signum: int) -> int:
    """The shell's convention: 128 + the signal's number."""
    return 128 + int(signum)


@contextmanager
def held() -> Iterator[None]:
    """Inside, SIGINT/SIGTERM/SIGHUP only wait: each is recorded by a handler of its own and
    delivered — to the handler that was there before — when the block ends. (A thread's
    signal mask would not do: CPython runs Python handlers in the main thread whichever
    thread the kernel picked, and a pool's threads block nothing.) Main thread only;
    elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    old = {s: signal.getsignal(s) for s in SIGNALS}
    for s, h in old.items():
        if h not in (signal.SIG_IGN, None):
            signal.signal(s, lambda n, f: got.append(n))
    try:
        yield
    finally:
        for s, h in old.items():
            if h not in (signal.SIG_IGN, None):
                signal.signal(s, h)
        if got:
            signal.raise_signal(got[0])


@contextmanager
def deferred() -> Iterator[None]:
    """Inside: a signal is recorded but raises nothing (for the last words of a command:
    printing the message, removing temp files). The record stays for :func:`pending`."""
    old = _state["raise"]
    _state["raise"] = False
    try:
        yield
    finally:
        _state["raise"] = old
