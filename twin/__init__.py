"""The MuJoCo side of wheelchair-twin: scene assembly, stepping, sensors, ground truth, logs.

Only this package imports mujoco. The heavy modules load lazily, so that
``twin.errors``, ``twin.observation`` and ``twin.dynamics`` stay importable by the pipeline
and identification without pulling MuJoCo in.
"""

import os as _os


def _headless_gl() -> None:
    """``MUJOCO_GL`` for a machine without a display, set once here — before dm_control or
    MuJoCo's renderer read it — so that ``import wheelchair_twin…`` never prints dm_control's
    GLFW warning: ``egl`` where libEGL loads, else ``disable`` (the twin renders nothing
    through OpenGL; meshcat draws in the browser). A value the user set, or a display, is
    left alone."""
    import sys

    env = _os.environ
    if "MUJOCO_GL" in env or not sys.platform.startswith("linux"):
        return
    if env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return
    import ctypes

    try:
        ctypes.CDLL("libEGL.so.1")
        env["MUJOCO_GL"] = "egl"
    except OSError:
        env["MUJOCO_GL"] = "disable"


_headless_gl()
