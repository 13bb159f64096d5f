"""``wheelchair-twin bench``: one module per section, each with ``run() -> dict`` of keys.

Every target is a ratio of two things measured side by side in the same process (or the
same pools), so that a busy machine slows both alike; the README's Speed table lists the
keys, their targets and today's figures.
"""

#: the sections, in the order they run (modules of this package)
SECTIONS = ("twin", "identification", "perception", "control", "loop", "view", "log", "sweep")
