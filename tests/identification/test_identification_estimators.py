"""Estimators on simulated 125 kg logs (issue 3 "Must show").

300 s at 10 Hz of the θ model (Martins et al. 2008, 125 kg occupant), σ = 0.01 on u and ω,
seeded multi-sine + random-step excitation within |u_ref| ≤ 1.2 m/s, |ω_ref| ≤ 1 rad/s.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from wheelchair_twin.identification.api import identify, identify_segments
from wheelchair_twin.identification.logs import Segment
from wheelchair_twin.identification.model import simulate
from wheelchair_twin.identification.simulate import U_MAX, W_MAX, simulated_log, write_log
from wheelchair_twin.pipeline.bench.identification import theta_error
from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.twin.dynamics import THETA_125KG, simulate_velocities

TRUTH = THETA_125KG


def assert_recovered(theta: np.ndarray) -> None:
    """θ1, θ4, θ6 within 1 %, θ3 and θ5 within ±0.002, θ2 within 20 %."""
    rel = np.abs(theta - TRUTH) / np.abs(TRUTH)
    assert rel[[0, 3, 5]].max() < 0.01, rel
    assert np.abs(theta - TRUTH)[[2, 4]].max() < 0.002, theta - TRUTH
    assert rel[1] < 0.20, rel


@pytest.fixture(scope="module")
def log125():
    return simulated_log(TRUTH, duration=300.0, sigma=0.01, seed=0)


@pytest.fixture(scope="module")
def files(log125, tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    write_log(d / "chair.csv", log125[0])
    write_log(d / "chair.mcap", log125[0])
    return d


def test_simulated_log_is_what_it_claims(log125):
    noisy, clean = log125
    assert len(noisy) == 3000 and np.allclose(np.diff(noisy.t), 0.1)
    assert np.abs(noisy.u_ref).max() <= U_MAX and np.abs(noisy.w_ref).max() <= W_MAX
    assert np.abs(noisy.u_ref).max() > 0.9 * U_MAX and np.abs(noisy.w_ref).max() > 0.9 * W_MAX
    noise = np.r_[noisy.u - clean.u, noisy.w - clean.w]
    assert noise.std() == pytest.approx(0.01, rel=0.05)
    # the log's truth agrees with the project's reference integrator (adaptive RK45)
    u, w = simulate_velocities(TRUTH, clean.t[:300], clean.u_ref, clean.w_ref)
    assert np.abs(u - clean.u[:300]).max() < 1e-6 and np.abs(w - clean.w[:300]).max() < 1e-6


def test_output_error_recovers_theta_and_ls_side_by_side(files):
    oe = identify([files / "chair.csv"], "casadi", holdout=0.0)
    ls = identify([files / "chair.csv"], "ls", holdout=0.0)
    print("\nθ true  ", np.round(TRUTH, 5))
    print("oe      ", np.round(oe.theta, 5), f"error {theta_error(oe.theta):.2e}")
    print("ls      ", np.round(ls.theta, 5), f"error {theta_error(ls.theta):.2e}")
    assert oe.solver["status"] == "converged" and oe.ok, oe.problems
    # a sensitivity simulation per accepted step, the start's and the final curvature's:
    # none is repeated (the polish reuses the minimum's, a new noise scale rescales)
    assert oe.solver["simulations"]["jacobians"] <= oe.solver["iterations"] + 2
    # the log records no delay: estimated, and it is the simulator's 0
    assert oe.delay_source == "estimated" and abs(oe.delay) < 0.002
    assert_recovered(oe.theta)
    assert oe.n_samples == 3000 and oe.fit_on == "estimation"
    assert np.all(oe.ci95[:, 0] < oe.theta) and np.all(oe.theta < oe.ci95[:, 1])
    # residuals are the noise: σ̂ ≈ 0.01
    np.testing.assert_allclose(oe.sigma, 0.01, rtol=0.05)
    # the LS baseline is reported next to it, computed on the same data
    np.testing.assert_array_equal(oe.ls_theta, ls.theta)
    assert np.all(np.isfinite(ls.theta)) and np.all(np.isfinite(ls.ci95))


def test_mcap_same_as_csv_and_cli_json(files, tmp_path, capsys):
    out = tmp_path / "theta.json"
    rc = main(["identify", str(files / "chair.mcap"), "--json", str(out),
               "--report", str(tmp_path / "report")])
    printed = capsys.readouterr().out
    assert rc == 0
    assert "θ2" in printed and "fit (held-out)" in printed
    data = json.loads(out.read_text())
    assert set(data) >= {"theta", "ci95", "method", "fit_percent"}
    assert data["method"] == "casadi" and len(data["theta"]) == 6 and data["ok"]
    assert np.shape(data["ci95"]) == (6, 2) and set(data["fit_percent"]) == {"u", "w"}
    theta = np.array(data["theta"])
    assert_recovered(theta)
    assert data["fit_percent"]["u"] > 95 and data["fit_percent"]["w"] > 95
    assert data["n_samples"] == 2400 and data["n_holdout"] == 600
    csv = identify([files / "chair.csv"], "oe", holdout=0.2)  # the estimator's other name
    assert csv.method == "casadi"
    np.testing.assert_allclose(csv.theta, theta, rtol=1e-9)
    report = tmp_path / "report"
    assert {p.name for p in report.iterdir()} == {"fit.png", "residuals.png",
                                                 "result.json", "summary.txt"}
    assert json.loads((report / "result.json").read_text())["theta"] == data["theta"]


def test_several_files_with_a_gap(log125, tmp_path):
    """Two experiments, one of them with a 20 s gap: nothing simulated across the gap."""
    seg = log125[0]
    keep = (seg.t < 100.0) | (seg.t >= 120.0)
    gappy = Segment(seg.t[keep], seg.u_ref[keep], seg.w_ref[keep], seg.u[keep], seg.w[keep])
    other, _ = simulated_log(TRUTH, duration=100.0, seed=11)
    write_log(tmp_path / "a.csv", gappy)
    write_log(tmp_path / "b.mcap", other)
    res = identify([tmp_path / "a.csv", tmp_path / "b.mcap"], holdout=0.0)
    assert [(s["source"].split("/")[-1], s["n"]) for s in res.segments] == [
        ("a.csv", 1000), ("a.csv", 1800), ("b.mcap", 1000)]
    assert_recovered(res.theta)
    # the segment after the gap starts afresh at 120 s (its own initial state)
    assert res.simulated[1].segment.t[0] == pytest.approx(120.0)


def test_encoder_window_biases_an_instantaneous_model():
    """Encoders averaging over the last 10 ms: modelling it removes a real bias."""
    noisy, _ = simulated_log(TRUTH, duration=300.0, seed=0, window=0.01)
    inst = identify_segments([noisy], window=0.0)
    win = identify_segments([noisy], window=0.01)
    assert_recovered(win.theta)
    rel_inst = np.abs(inst.theta - TRUTH) / TRUTH
    rel_win = np.abs(win.theta - TRUTH) / TRUTH
    print("\ninstantaneous model rel. error", np.round(rel_inst, 4))
    print("windowed model rel. error     ", np.round(rel_win, 4))
    assert rel_inst[1] > 3 * rel_win[1]  # θ2 (the fast angular mode) is what suffers
    assert rel_inst[0] > rel_win[0]


@pytest.mark.slow
def test_interval_coverage_over_30_seeds():
    inside = np.zeros(6, int)
    for seed in range(30):
        noisy, _ = simulated_log(TRUTH, duration=300.0, seed=seed)
        res = identify_segments([noisy])
        inside += (res.ci95[:, 0] <= TRUTH) & (TRUTH <= res.ci95[:, 1])
        assert_recovered(res.theta)
    print("\n95 % intervals containing θ, per parameter, of 30:", inside)
    assert np.all(inside >= 25), inside


def test_model_integrator_matches_reference():
    noisy, _ = simulated_log(TRUTH, duration=30.0, seed=5)
    x, _ = simulate(TRUTH, noisy.t, noisy.u_ref, noisy.w_ref, (0.0, 0.0))
    u, w = simulate_velocities(TRUTH, noisy.t, noisy.u_ref, noisy.w_ref)
    assert np.abs(x[:, 0] - u).max() < 1e-5 and np.abs(x[:, 1] - w).max() < 1e-4
