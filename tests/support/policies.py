"""Hand-written user policies for the tests of the policy protocol (pipeline/policy.py):
what a user would write, knowing only the README's "Python API"."""

from __future__ import annotations

import math

import numpy as np

from wheelchair_twin.twin.observation import Observation


class StraightThenStop:
    """Drive straight ahead at ``speed`` until the laser sees a return within ``stop_at``
    of the laser in a ±20° cone ahead, then stop; done once stopped for a second.

    It keeps what it was given, so that tests can check it never saw the truth.
    """

    speed = 0.3  # m/s
    stop_at = 1.2  # m
    cone = math.radians(20)

    def reset(self, info) -> None:
        self.info = info
        self.seen: list[Observation] = []
        self.stopped_at: float | None = None

    def act(self, observation: Observation) -> tuple[float, float]:
        self.seen.append(observation)
        scan = observation.scan
        ahead = np.abs(scan.angles) < self.cone
        near = bool(np.any(scan.ranges[ahead] < self.stop_at))  # nan, inf compare False
        if near and self.stopped_at is None:
            self.stopped_at = observation.t
        if self.stopped_at is not None:
            return 0.0, 0.0
        return self.speed, 0.0

    @property
    def done(self) -> bool:
        return self.stopped_at is not None and self.seen[-1].t - self.stopped_at >= 1.0


class NoAct:
    """Not a policy: it has reset() but no act()."""

    def reset(self, info) -> None:
        pass
