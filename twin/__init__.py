"""The MuJoCo side of wheelchair-twin: scene assembly, stepping, sensors, ground truth, logs.

Only this package imports mujoco. The heavy modules load lazily, so that
``twin.errors``, ``twin.observation`` and ``twin.dynamics`` stay importable by the pipeline
and identification without pulling MuJoCo in.
"""
