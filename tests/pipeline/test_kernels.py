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
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty"), "MUJOCO_GL": "egl",
           "NUMBA_DISABLE_JIT": "0"}  # about the compiled kernels, whatever this run uses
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


def _pipeline_outputs() -> list:
    """Features, doorways and SLAM states of a short drive through three ray-cast rooms
    (one per disposition): every kernel's output, as plain arrays."""
    import numpy as np

    from wheelchair_twin.pipeline.bench.raycast2d import cast, room, start_pose
    from wheelchair_twin.pipeline.perception.doorway import detect_all
    from wheelchair_twin.pipeline.perception.features import extract
    from wheelchair_twin.pipeline.slam.ekf import Slam

    out = []
    for seed, disposition in enumerate(("left", "middle", "right")):
        rng = np.random.default_rng(seed)
        rm = room(rng, 0.9, disposition)
        pose, slam = start_pose(rng, rm, heading=0.3), Slam()
        for _ in range(8):
            sc = cast(rm.walls, pose, mount=(0.62, 0.0), rng=rng, dropout=0.02)
            f = extract(sc)
            doors = detect_all(sc, f)
            out += [f.rho, f.alpha, f.line_cov, f.endpoints, f.corners, f.corner_cov]
            out += [np.concatenate((d.midpoint, d.covariance.ravel(), d.jambs.ravel()))
                    for d in doors]
            if slam.started:
                slam.predict(0.3, 0.05, 0.1)
                slam.update(f, doors[0] if doors else None)
                out += [slam.x.copy(), slam.P.copy()]
            elif doors:
                slam.start(f, doors[0])
            pose = pose + np.array([0.03 * np.cos(pose[2]), 0.03 * np.sin(pose[2]), 0.005])
    return out


def test_plain_python_kernels_give_the_compiled_results():
    """NUMBA_DISABLE_JIT=1 runs the kernels as Python (to step through them in a
    debugger): the same features, doorways and SLAM states, to the bit, as compiled. The
    other mode runs in a subprocess."""
    import pickle
    from pathlib import Path

    import numpy as np

    from wheelchair_twin.pipeline.kernels import JIT

    here = Path(__file__).resolve().parent
    support = here.parent / "support"
    code = ("import pickle, sys; sys.path[:0] = sys.argv[1:3]; import test_kernels; "
            "sys.stdout.buffer.write(pickle.dumps(test_kernels._pipeline_outputs()))")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if JIT else "0", "MUJOCO_GL": "egl"}
    other = pickle.loads(subprocess.run([sys.executable, "-c", code, str(here), str(support)],
                                        env=env, capture_output=True, check=True).stdout)
    ours = _pipeline_outputs()
    assert len(ours) == len(other) > 100
    assert all(np.array_equal(a, b) for a, b in zip(ours, other, strict=True))
