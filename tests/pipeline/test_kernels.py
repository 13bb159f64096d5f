"""The compiled kernels' cache check and warm-up (pipeline/warmup.py)."""

import os
import subprocess
import sys

from wheelchair_twin.pipeline import warmup as jit
from wheelchair_twin.pipeline.perception import doorway, features
from wheelchair_twin.pipeline.slam import ekf as slam


def test_warm_up_leaves_every_kernel_on_disk():
    jit.warm_up()
    assert jit.compiled_on_disk(doorway, features, slam)


def test_an_empty_cache_is_reported_and_announced(tmp_path):
    code = ("import io; from wheelchair_twin.pipeline import warmup as jit; "
            "from wheelchair_twin.pipeline.perception import doorway, features; "
            "from wheelchair_twin.pipeline.slam import ekf as slam; "
            "print(jit.compiled_on_disk(doorway, features, slam)); "
            "s = io.StringIO(); jit.announce_compilation(s); print('compiling' in s.getvalue())")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty"), "MUJOCO_GL": "egl"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out == ["False", "True"]


def test_kernels_are_found():
    assert all(len(jit._kernels(m)) >= 5 for m in (doorway, features, slam))


def test_ctrl_c_while_compiling_is_an_interrupt_not_numbas_error():
    """numba can turn a KeyboardInterrupt during compilation into an error of its own
    (seen: a RuntimeError while it saved the cache); warm_up reports the interrupt."""
    import signal

    import pytest

    # as in an interactive run (a job started in the background inherits SIGINT ignored)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with jit._interruptible():
                try:
                    os.kill(os.getpid(), signal.SIGINT)
                except KeyboardInterrupt:
                    raise RuntimeError("no compiled object yet") from None
        with pytest.raises(RuntimeError):  # without a Ctrl-C, errors stay what they are
            with jit._interruptible():
                raise RuntimeError("a real error")
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, before)
