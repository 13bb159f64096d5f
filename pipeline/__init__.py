"""What runs against the twin, as on the real chair: perception, SLAM, planning, control.

Nothing here imports mujoco or reads ground truth; stages are fed plain dataclasses.
"""
