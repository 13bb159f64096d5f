"""The runner's SLAM frame (pipeline/evaluation/run.py): a pipeline that drops its SLAM and
starts another (a doorway left unconfirmed, then found again) has a new global frame, and
each estimate is judged in its own."""

from __future__ import annotations

import numpy as np

from wheelchair_twin.pipeline.evaluation.run import Episode
from wheelchair_twin.pipeline.geometry import compose, inverse
from wheelchair_twin.pipeline.loop import Phase, Snapshot
from wheelchair_twin.twin.scenario import random_scenario


def frames_first(ep: Episode) -> np.ndarray:
    return next(s.slam_frame for s in ep.samples if s.slam_frame is not None)


class _PerfectSlamThatRestarts:
    """Turns in place at 0.5 rad/s; 'starts' a SLAM at 0.5 s, drops it at 1.0 s, starts
    another at 1.3 s. Its estimate is exact in the frame of the SLAM running: the chair's
    true pose when that SLAM started (a test double reading the truth, as no pipeline may)."""

    def __init__(self, twin) -> None:
        self.twin, self.started, self.frame, self.t = twin, False, None, 0.0
        self.phase = Phase.TRACK

    def act(self, obs):
        self.t = obs.t
        started = 0.5 <= obs.t < 1.0 or obs.t >= 1.3
        if started and not self.started:
            self.frame = self.twin.truth().axle.copy()
        self.started = started
        return 0.0, 0.5

    def snapshot(self, t: float) -> Snapshot:
        if not self.started:
            return Snapshot(t, self.phase, None, None, None, None, None, 0, np.zeros(6))
        pose = compose(inverse(self.frame), self.twin.truth().axle)
        return Snapshot(t, self.phase, pose, np.diag([1e-4, 1e-4, 1e-4]), None, None, None,
                        0, np.zeros(6))


def test_each_estimate_is_judged_in_the_frame_of_its_own_slam():
    """The error of an exact estimate is zero. Judged in the frame of the first SLAM (the
    old runner), the second SLAM's estimates were off by the 0.4 rad the chair turned
    between the two starts: NEES in the thousands, as in 4–5 % of the runs of the people
    sweeps (seeds 20018, 70086: 'meters of SLAM error' that were the runner's)."""
    ep = Episode(random_scenario(3))
    pol = _PerfectSlamThatRestarts(ep.twin)
    obs = ep.reset()
    second = None
    while ep.twin.time < 2.0:
        u, w = pol.act(obs)
        ep.record(obs, u, w, pol)
        if pol.started and obs.t >= 1.3 and second is None:
            second = pol.frame.copy()
        obs = ep.step(u, w)
    m = ep.judge("timeout")
    np.testing.assert_allclose(ep.frame, second)  # the frame of the SLAM at the end
    assert abs(second[2] - frames_first(ep)[2]) > 0.3  # the chair turned in between
    frames = [s.slam_frame for s in ep.samples if s.slam_frame is not None]
    assert len({tuple(np.round(f, 9)) for f in frames}) == 2  # two SLAMs, two frames
    assert all(s.slam_frame is None for s in ep.samples if s.est_axle is None)
    assert m.nees_mean < 1e-9
    # the same samples judged in the first SLAM's frame, as before, are far off
    first = frames[0]
    for s in ep.samples:
        if s.slam_frame is not None:
            s.slam_frame = first
    assert ep.judge("timeout").nees_mean > 100.0
