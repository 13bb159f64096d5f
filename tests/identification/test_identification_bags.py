"""Identification against logs it did not write (issue 12 item 7): asynchronous bags of an
independent simulator of the θ model (``identification_bags``: solve_ivp, rosbags'
writers) at several rates and phases, with and without an input delay, in every
container, must meet the issue-3 targets: θ1, θ4, θ6 within 1 %, θ3, θ5 within ±0.002,
θ2 within 20 %.

Tuning and assertion are kept apart. The estimator's settings (RK4 step ≤ 10 ms, the
delay range −50…500 ms, the HAC bandwidth, the bag gap rule) and the bags' make-up
(300 s, σ = 0.005, 2 ms jitter, 3 % dropped messages, the first command 1.3 s late) were
chosen on seeds 0, 1 and 2 of the first six cases below (largest error 0.63 of its
target). The test asserts on seeds 11 and 12, which were not looked at, and on a rate
pair not used in tuning (odometry 25 Hz, commands 15 Hz, 80 ms delay).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from identification_bags import BagSpec, record, simulate, write_ros1_bag

from wheelchair_twin.identification.api import identify
from wheelchair_twin.twin.dynamics import THETA_125KG

TRUTH = THETA_125KG
COMMON = dict(duration=300.0, sigma=0.005, jitter=0.002, drop=0.03, first_cmd=1.3,
              odom_phase=0.013, cmd_phase=0.007)
CASES = {
    # name: (spec fields, container)
    "odom 10 Hz, cmd 5 Hz": (dict(odom_hz=10, cmd_hz=5), "mcap"),
    # the example: commands 2 ms after each odometry sample
    "odom 10 Hz, cmd 10 Hz +2 ms": (dict(odom_hz=10, cmd_hz=10, odom_phase=0.0,
                                        cmd_phase=0.002), "sqlite3"),
    "odom 20 Hz, cmd 50 Hz, 120 ms": (dict(odom_hz=20, cmd_hz=50, delay=0.12), "mcap split"),
    "odom 50 Hz, cmd 20 Hz, 150 ms": (dict(odom_hz=50, cmd_hz=20, delay=0.15), "sqlite3"),
    "odom 100 Hz, cmd 30 Hz, 50 ms, stamped": (dict(odom_hz=100, cmd_hz=30, delay=0.05,
                                                    stamped_cmd=True), "mcap"),
    "odom 50 Hz, cmd 20 Hz, 300 ms": (dict(odom_hz=50, cmd_hz=20, delay=0.3), "ros1"),
    # not used in tuning
    "odom 25 Hz, cmd 15 Hz, 80 ms": (dict(odom_hz=25, cmd_hz=15, delay=0.08),
                                     "sqlite3 split"),
}


def _write(tmp_path, name: str, spec: BagSpec, container: str):
    path = tmp_path / name.replace(" ", "_").replace(",", "")
    if container == "ros1":
        rec = simulate(TRUTH, spec)
        return write_ros1_bag(path.with_suffix(".bag"), rec, spec), rec
    storage, *split = container.split()
    return record(path, TRUTH, spec.with_(storage=storage, split=bool(split)))


def assert_targets(theta: np.ndarray) -> None:
    rel = np.abs(theta - TRUTH) / np.abs(TRUTH)
    assert rel[[0, 3, 5]].max() <= 0.01, rel
    assert np.abs(theta - TRUTH)[[2, 4]].max() <= 0.002, theta - TRUTH
    assert rel[1] <= 0.20, rel


@pytest.mark.slow
@pytest.mark.parametrize("seed", [11, 12])
@pytest.mark.parametrize("name", list(CASES))
def test_independent_bags_meet_the_targets(tmp_path, name, seed):
    fields, container = CASES[name]
    spec = BagSpec(seed=seed, **{**COMMON, **fields})
    path, rec = _write(tmp_path, name, spec, container)
    t0 = time.perf_counter()
    res = identify([path])
    took = time.perf_counter() - t0
    rel = (res.theta - TRUTH) / TRUTH
    print(f"\n{name} [{container}] seed {seed}: {res.n_samples + res.n_holdout} odometry "
          f"samples, read + identify {took:.2f} s; θ rel. error {np.round(rel, 4)}, θ3/θ5 abs "
          f"{np.round((res.theta - TRUTH)[[2, 4]], 4)}; delay {res.delay * 1000:.2f} ms "
          f"(true {spec.delay * 1000:g}); fit u {res.fit_percent['u']:.1f} %, ω "
          f"{res.fit_percent['w']:.1f} %")
    assert res.ok, res.problems
    assert_targets(res.theta)
    assert res.delay_source == "estimated"
    assert res.delay == pytest.approx(spec.delay, abs=0.002)
    lo, hi = res.delay_ci95
    assert hi - lo < 0.01


@pytest.mark.slow
def test_one_recording_in_every_container_gives_the_same_theta(tmp_path):
    """The same 300 s recording (odometry 50 Hz, commands 20 Hz, 150 ms delay) as rosbag2
    folders (mcap, sqlite3, each also split in two), a ROS 1 bag and single .mcap / .db3
    files: identical estimates, each within the targets; read and identify times printed
    per container."""
    from identification_bags import write_bag

    from wheelchair_twin.identification.logs import read_log

    spec = BagSpec(seed=21, odom_hz=50, cmd_hz=20, delay=0.15, **COMMON)
    rec = simulate(TRUTH, spec)
    paths = {
        "rosbag2 folder, mcap": write_bag(tmp_path / "mcap", rec, spec),
        "rosbag2 folder, sqlite3": write_bag(tmp_path / "sqlite3", rec,
                                             spec.with_(storage="sqlite3")),
        "rosbag2 folder, mcap, split": write_bag(tmp_path / "msplit", rec,
                                                 spec.with_(split=True)),
        "rosbag2 folder, sqlite3, split": write_bag(tmp_path / "ssplit", rec,
                                                    spec.with_(storage="sqlite3", split=True)),
        "ROS 1 .bag": write_ros1_bag(tmp_path / "run.bag", rec, spec),
    }
    paths["single .mcap file"] = sorted((tmp_path / "mcap").glob("*.mcap"))[0]
    paths["single .db3 file"] = sorted((tmp_path / "sqlite3").glob("*.db3"))[0]
    identify([paths["single .mcap file"]])  # the casadi Functions built
    first = None
    print("\n| container | read s | identify s (reading included) | θ1 | θ2 | θ3 | θ4 | θ5 | "
          "θ6 | delay ms |\n|---|---|---|---|---|---|---|---|---|---|")
    for name, path in paths.items():
        t0 = time.perf_counter()
        read_log(path)
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = identify([path])
        t_id = time.perf_counter() - t0
        rel = (res.theta - TRUTH) / TRUTH
        ab = res.theta - TRUTH
        print(f"| {name} | {t_read:.2f} | {t_id:.2f} | {100 * rel[0]:+.3f} % | "
              f"{100 * rel[1]:+.2f} % | {ab[2]:+.4f} | {100 * rel[3]:+.3f} % | {ab[4]:+.4f} | "
              f"{100 * rel[5]:+.3f} % | {1000 * res.delay:.2f} |")
        assert res.ok and res.delay == pytest.approx(0.15, abs=0.002)
        assert_targets(res.theta)
        if first is None:
            first = res.theta
        np.testing.assert_allclose(res.theta, first, rtol=1e-9)
