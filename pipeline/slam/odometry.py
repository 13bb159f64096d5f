"""Encoder dead reckoning with the same interface as the SLAM (a baseline, not the paper's).

The paper runs its SLAM without odometry; this localizer uses nothing but odometry, so
that the closed loop can be compared against it and run where no map is wanted. The
global frame is the chair's pose when the door is first detected (paper §II-D), as in
:class:`pipeline.slam.ekf.Slam`; the door stays where it was first seen.
"""

from __future__ import annotations

import math

import numpy as np

from wheelchair_twin.pipeline.perception.doorway import Doorway
from wheelchair_twin.pipeline.perception.features import Features


class OdometryLocalizer:
    """Pose of the axle centre by integrating the encoders' (u, ω) (paper eq. 2, a = 0)."""

    def __init__(self, sigma_u: float = 0.02, sigma_w: float = 0.02) -> None:
        self.sigma_u, self.sigma_w = sigma_u, sigma_w
        self.pose = np.zeros(3)
        self.pose_cov = np.zeros((3, 3))
        self.door = np.zeros(2)
        self.door_cov = np.eye(2)
        self.door_normal = np.array([1.0, 0.0])

    def start(self, features: Features, doorway: Doorway) -> None:
        self.pose = np.zeros(3)
        self.pose_cov = np.zeros((3, 3))
        self.door = np.asarray(doorway.midpoint, float).copy()
        self.door_cov = np.asarray(doorway.covariance, float).copy()
        self.door_normal = np.asarray(doorway.normal, float).copy()

    def predict(self, u: float, w: float, dt: float) -> None:
        x, y, psi = self.pose
        c, s = math.cos(psi), math.sin(psi)
        self.pose = np.array([x + dt * u * c, y + dt * u * s,
                              math.remainder(psi + dt * w, 2 * math.pi)])
        F = np.array([[1, 0, -dt * u * s], [0, 1, dt * u * c], [0, 0, 1]])
        G = np.array([[dt * c, 0], [dt * s, 0], [0, dt]])
        Q = np.diag([self.sigma_u**2, self.sigma_w**2])
        self.pose_cov = F @ self.pose_cov @ F.T + G @ Q @ G.T

    def update(self, features: Features, doorway: Doorway | None) -> None:
        """Odometry ignores the scan."""
