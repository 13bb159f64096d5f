"""A signal that lands inside a ctypes callback (llvmlite's object-cache hooks, which numba
runs while it compiles or loads a kernel) is delivered again once the callback has returned,
instead of being raised where ctypes would print it and swallow it."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import time

import pytest

from wheelchair_twin.twin import interrupts

# the callback's code, as if it were llvmlite's (the handler knows it by its file name)
_CALLBACK_SRC = """
def compare(a, b):
    if not hit:
        hit.append(1)
        os.kill(os.getpid(), signal.SIGINT)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.3:  # Python code runs: the handler is called here
            pass
    return 0
"""


def _llvmlite_like_callback(hit: list):
    scope = {"os": os, "signal": signal, "time": time, "hit": hit}
    exec(compile(_CALLBACK_SRC, "/site-packages/llvmlite/binding/fake.py", "exec"), scope)
    return scope["compare"]


@pytest.fixture
def installed_handler():
    old = signal.getsignal(signal.SIGINT)
    interrupts.reset()
    signal.signal(signal.SIGINT, interrupts._handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        interrupts.reset()


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_signal_in_a_ctypes_callback_is_raised_after_it(installed_handler, monkeypatch):
    ignored = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: ignored.append(u))
    libc = ctypes.CDLL(None)
    cmp_t = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
    hit: list = []
    cb = cmp_t(_llvmlite_like_callback(hit))
    arr = (ctypes.c_int * 4)(4, 3, 2, 1)
    with pytest.raises(interrupts.Interrupted):
        libc.qsort(arr, 4, ctypes.sizeof(ctypes.c_int), cb)  # returns; then it is raised
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:  # the redelivery lands here
            pass
    assert hit and ignored == [], [str(u.exc_value) for u in ignored]
    assert interrupts.pending() == signal.SIGINT


def test_signal_in_plain_code_raises_at_once(installed_handler):
    with pytest.raises(interrupts.Interrupted):
        os.kill(os.getpid(), signal.SIGINT)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:
            pass


def test_sealed_handler_redelivers_nothing(installed_handler):
    interrupts.seal()
    interrupts._redeliver(signal.SIGINT)  # sealed: no signal sent (else the test dies)
    interrupts._handler(signal.SIGINT, None)
    assert interrupts.pending() is None


_BUSY_SRC = """
def busy(*_):
    if not hit:
        hit.append(1)
        os.kill(os.getpid(), signal.SIGINT)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.3:  # the handler runs here, where it cannot unwind
            pass
"""


def _busy_callback(hit: list):
    scope = {"os": os, "signal": signal, "time": time, "hit": hit}
    exec(compile(_BUSY_SRC, "<callback>", "exec"), scope)
    return scope["busy"]


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("where", ["weakref callback", "__del__"])
def test_signal_in_a_weakref_callback_or_del_is_raised_after_it(installed_handler,
                                                               monkeypatch, where):
    """CI, stop 20: SIGINT landed in importlib's module-lock weakref callback during an
    import of run-record, and Python printed "Exception ignored in <function
    _get_module_lock.<locals>.cb>" with a traceback. The unraisable hook keeps it silent and
    the signal is raised again after the callback."""
    import gc
    import weakref

    ignored = []
    monkeypatch.setitem(interrupts._state, "previous_hook", lambda u: ignored.append(u))
    monkeypatch.setattr(sys, "unraisablehook", interrupts._unraisable)
    hit: list = []
    busy = _busy_callback(hit)

    class Thing:
        pass

    if where == "__del__":
        Thing.__del__ = lambda self: busy()
    with pytest.raises(interrupts.Interrupted):
        thing = Thing()
        ref = weakref.ref(thing, busy) if where == "weakref callback" else None
        del thing
        gc.collect()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:  # the redelivery lands here
            pass
    del ref
    assert hit and ignored == [], [str(u.exc_value) for u in ignored]
    assert interrupts.pending() == signal.SIGINT


def test_other_unraisable_exceptions_go_to_the_previous_hook(monkeypatch):
    seen = []
    monkeypatch.setitem(interrupts._state, "previous_hook", lambda u: seen.append(u))

    class U:
        exc_value = ValueError("x")

    interrupts._unraisable(U)
    assert seen == [U]
