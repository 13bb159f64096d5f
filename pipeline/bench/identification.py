"""Identification bench (issue 3 "Must show", issue 12 item 6): 3000 samples, timed.

``run()`` simulates a 125 kg log (θ of Martins et al. 2008), 300 s at 10 Hz = 3000 samples,
σ = 0.01 noise on u and ω, seed 0, and identifies it with both methods on all samples (no
hold-out, the delay known to be 0): wall times ``identify_s`` (output error, started from
the least-squares estimate, which is included in the time) and ``identify_ls_s``, and
errors ``identify_error`` / ``identify_ls_error``: the largest of the *relative* errors of
θ1, θ4, θ6 and the *absolute* errors of θ3, θ5 (the shape of the issue's acceptance: 1 %
and ±0.002), plus the per-parameter relative errors under ``*_rel_errors``.

``identify_async_s``: the same for an asynchronous log as a real chair's bag has it —
3000 odometry samples at 50 Hz and commands at 20 Hz with their own phases and 1 ms jitter,
acting 50 ms after their stamps — with the delay *estimated* (``identify_async_delay_s``
the estimate). ``identify_graph_s``: building the casadi Functions of the simulation
(:func:`identification.model.build`), once per process, before the clocks start.
The ``wheelchair-twin bench`` command merges this dict into its JSON.

:func:`solver_comparison` (``python -m wheelchair_twin.pipeline.bench.identification
--solvers``, not part of the bench) solves the same output-error problem — the 3000-sample
log, d known, the noise scales of the least-squares start — with the estimator's
Levenberg–Marquardt loop and with casadi's ``nlpsol`` (IPOPT; ``sqpmethod`` with qrqp),
both given the Gauss–Newton Hessian JᵀJ and the gradient Jᵀr from the same sensitivity
Functions, and IPOPT with casadi's own AD of the simulation graph: the measurement behind
the choice of solver in :mod:`identification.output_error`.
"""

from __future__ import annotations

import time

import numpy as np

from wheelchair_twin.identification.api import identify_segments
from wheelchair_twin.identification.simulate import simulated_async_log, simulated_log
from wheelchair_twin.twin.dynamics import THETA_125KG

ASYNC_DELAY = 0.05


def theta_error(theta: np.ndarray, truth: np.ndarray = THETA_125KG) -> float:
    """max(|Δθ_i|/θ_i for i = 1, 4, 6; |Δθ_i| for i = 3, 5)."""
    theta = np.asarray(theta, float)
    rel = np.abs(theta[[0, 3, 5]] - truth[[0, 3, 5]]) / np.abs(truth[[0, 3, 5]])
    ab = np.abs(theta[[2, 4]] - truth[[2, 4]])
    return float(max(rel.max(), ab.max()))


def run(seed: int = 0, samples: int = 3000) -> dict:
    """Time and score both estimators on one simulated log, and the asynchronous one."""
    from wheelchair_twin.identification.model import build

    seg, _ = simulated_log(THETA_125KG, duration=samples * 0.1, sigma=0.01, seed=seed)
    t0 = time.perf_counter()
    build()
    out: dict = {"identify_samples": len(seg), "identify_graph_s": time.perf_counter() - t0}
    for key, method in (("identify", "casadi"), ("identify_ls", "ls")):
        t0 = time.perf_counter()
        res = identify_segments([seg], method=method, delay=0.0)
        out[f"{key}_s"] = time.perf_counter() - t0
        out[f"{key}_error"] = theta_error(res.theta)
        out[f"{key}_rel_errors"] = [float(v) for v in (res.theta - THETA_125KG) / THETA_125KG]
    aseg = simulated_async_log(THETA_125KG, samples, delay=ASYNC_DELAY, seed=seed)
    t0 = time.perf_counter()
    res = identify_segments([aseg], delay=None)
    out["identify_async_s"] = time.perf_counter() - t0
    out["identify_async_error"] = theta_error(res.theta)
    out["identify_async_rel_errors"] = [float(v)
                                        for v in (res.theta - THETA_125KG) / THETA_125KG]
    out["identify_async_delay_s"] = float(res.delay)
    return out


def _simulation_mx(grid, h: float, theta, x0, derivs: bool):
    """The node states (2 × N) and, with ``derivs``, their sensitivities to (θ, x₀) (2 × 8N)
    of a one-segment grid with W = 0, as a casadi MX graph of the model's block Functions
    (the numeric path of :func:`identification.model.shoot`, as an expression)."""
    import casadi as ca

    from wheelchair_twin.identification import model

    lay = model._layout(grid, h)
    blk = model._block(derivs, False, False)
    steps = model.CHUNK * model.BLOCK
    x, S = ca.DM.zeros(2), ca.DM.zeros(2, 8)
    X, SS = [], []
    for k in range(lay.n_steps // steps):
        s, c = slice(k * steps, (k + 1) * steps), slice(k * model.BLOCK, (k + 1) * model.BLOCK)
        z = ca.DM(lay.z[c][None, :])
        start = ca.repmat(x0, 1, model.BLOCK) * ca.repmat(z, 2, 1)
        args = [x] + ([S] if derivs else []) + [theta, ca.DM(lay.U[s].T),
                                                 ca.DM(lay.H[s][None, :]), z, start]
        out = blk.call(args)
        X.append(out[0])
        x = out[0][:, -1]
        if derivs:
            SS.append(out[1])
            S = out[1][:, -8:]
    node_step = np.full(grid.n_nodes, -1)
    node_step[grid.frm + 1] = lay.last
    meas = node_step[grid.meas_node[1:]].tolist()
    Xall = ca.horzcat(*X)
    Y = ca.horzcat(x0, Xall[:, meas])
    if not derivs:
        return Y, None
    Sall = ca.horzcat(*SS)
    E = np.zeros((2, 8))
    E[0, 6] = E[1, 7] = 1.0
    J = ca.horzcat(*[ca.vec(ca.horzcat(ca.DM(E[:, c]), Sall[:, [8 * m + c for m in meas]]))
                     for c in range(8)])
    return Y, J


def solver_comparison(seed: int = 0, samples: int = 3000) -> dict:
    """Time one solve of the bench's output-error problem at fixed weights by each solver:
    seconds, iterations, sensitivity simulations and the θ error (see the module
    docstring)."""
    import casadi as ca

    from wheelchair_twin.identification import least_squares, output_error
    from wheelchair_twin.identification.grid import build_grid
    from wheelchair_twin.identification.model import H_MAX, build

    build()
    seg, _ = simulated_log(THETA_125KG, duration=samples * 0.1, sigma=0.01, seed=seed)
    ls = least_squares.estimate([seg])
    grid = build_grid([seg], 0.0, 0.0)
    p0 = np.r_[np.maximum(ls.theta, np.where(output_error.POSITIVE, 10 * output_error.EPS,
                                               -np.inf)), grid.Y[0]]
    out: dict = {}
    # the estimator's loop
    problem = output_error._Problem([seg], 0.0, 0.0, False, H_MAX)
    scale = output_error._scales(problem, p0)
    problem.simulations.update(residuals=0, jacobians=0)
    lb, ub = output_error._bounds(problem, output_error.DELAY_BOUNDS)
    t0 = time.perf_counter()
    p, status, iters = output_error._levenberg_marquardt(problem, p0, scale, lb, ub,
                                                         max_iter=200, deadline=None,
                                                         progress=None)
    out["lm"] = {"s": time.perf_counter() - t0, "status": status, "iterations": iters,
                 "calls": dict(problem.simulations), "error": theta_error(p[:6])}
    # casadi's nlpsol on the same problem
    th, x0, w = ca.MX.sym("theta", 6), ca.MX.sym("x0", 2), ca.MX.sym("w", 2)
    pv = ca.vertcat(th, x0)
    weight = ca.repmat(1 / w, grid.n_meas, 1)
    data = ca.DM(grid.Y.T)
    Y, _ = _simulation_mx(grid, H_MAX, th, x0, False)
    Yd, Jy = _simulation_mx(grid, H_MAX, th, x0, True)
    f = 0.5 * ca.sumsqr(ca.vec(data - Y) * weight)
    r_d = ca.vec(data - Yd) * weight
    J = -Jy * ca.repmat(weight, 1, 8)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 0)

    def hessian(JtJ):
        return ca.Function("gn_hess", [pv, w, lam_f, lam_g], [lam_f * JtJ],
                           ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])

    grad = ca.Function("gn_grad", [pv, w], [0.5 * ca.sumsqr(r_d), ca.mtimes(J.T, r_d)],
                       ["x", "p"], ["f", "grad_f_x"])
    jac_fg = ca.Function("gn_jac_fg", [pv, w], [0.5 * ca.sumsqr(r_d), ca.mtimes(J.T, r_d),
                                                 ca.MX(0, 1), ca.MX(0, 8)],
                         ["x", "p"], ["f", "grad_f_x", "g", "jac_g_x"])
    r_ad = ca.vec(data - Y) * weight
    J_ad = ca.jacobian(r_ad, pv)
    quiet = {"print_time": False}
    ip = {"ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10}
    variants = {
        "ipopt": ("ipopt", {**quiet, **ip, "grad_f": grad,
                            "hess_lag": hessian(ca.triu(ca.mtimes(J.T, J)))}),
        "sqpmethod": ("sqpmethod", {**quiet, "print_header": False, "print_iteration": False,
                                    "qpsol": "qrqp", "jac_fg": jac_fg,
                                    "qpsol_options": {"print_iter": False,
                                                      "print_header": False,
                                                      "print_info": False},
                                    "hess_lag": hessian(ca.mtimes(J.T, J)),
                                    "tol_du": 1e-10, "tol_pr": 1e-10}),
        "ipopt_generic_ad": ("ipopt", {**quiet, **ip, "hess_lag": hessian(
            ca.triu(ca.mtimes(J_ad.T, J_ad)))}),
    }
    lbx = np.r_[np.where(output_error.POSITIVE, output_error.EPS, -np.inf), -np.inf, -np.inf]
    for name, (plugin, opts) in variants.items():
        t0 = time.perf_counter()
        solver = ca.nlpsol(name, plugin, {"x": pv, "p": w, "f": f}, opts)
        built = time.perf_counter() - t0
        t0 = time.perf_counter()
        sol = solver(x0=p0, p=scale, lbx=lbx)
        took = time.perf_counter() - t0
        st = solver.stats()
        calls = {k[7:]: int(v) for k, v in st.items() if k.startswith("n_call_") and v}
        out[name] = {"s": took, "build_s": built, "status": st["return_status"],
                     "iterations": int(st["iter_count"]), "calls": calls,
                     "error": theta_error(np.asarray(sol["x"]).ravel()[:6])}
    return out


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    print(json.dumps(solver_comparison() if "--solvers" in sys.argv else run(), indent=2))
