"""The shooting grid: where the model is integrated, with commands in continuous time.

A log has measurements (odometry) at times t_k and a command signal that is piecewise
constant between its own time stamps s_j (issue 12 item 1): a real chair's ``/cmd_vel``
and ``/odom`` come from different nodes at their own rates and phases. The command acts
on the chair after an input delay d (a dead time between command and motor), i.e. the
input at model time τ is the command in force at τ − d. An encoder that differences
ticks over the last W seconds reports the mean of (u, ω) over [t_k − W, t_k].

For each segment the grid has a node at

* every measurement time t_k (*fixed* nodes: the residuals live here),
* every window start t_k − W (fixed; only when W > 0),
* every effective switch time s_j + d where the command changes value (*switch* nodes,
  they move with d),

and an interval between consecutive nodes, over which the command is constant. The
multiple-shooting estimator (:mod:`identification.output_error`) has one state per node
and one continuity constraint per interval, so a command that arrives between two
measurements acts from its own time on, not from the next measurement.

Equal-time fixed nodes are merged (within ``MERGE_TOL``). A switch node that falls on a
fixed node is merged with it when the delay is given; when the delay is estimated it is
kept as a zero-length interval, so that the derivative with respect to d (the two
intervals beside a switch node change their lengths by ±1 per unit of d) is the
one-sided derivative of the true piecewise flow.

The first node of a segment is its first kept measurement's window start (or the
measurement itself when W = 0); measurements whose window (shifted by d) starts before
the first command of the log are dropped — nothing is known of what drove the chair then.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: Fixed nodes closer than this (s) are one node.
MERGE_TOL = 1e-9


@dataclass
class Grid:
    """Nodes, intervals and measurements of a list of segments, for a window and a delay.

    Attributes:
        times: (N,) node times (s), segment after segment.
        node_seg: (S+1,) first node of each segment (cumulative; last = N).
        frm: (M,) node where each interval starts (it ends at ``frm + 1``).
        tau: (M,) interval lengths (s), ≥ 0.
        ref: (M, 2) the command (u_ref, ω_ref) on each interval.
        dtau_dd: (M,) ∂τ/∂d: +1 if the interval ends at a switch node, −1 if it starts at
            one, 0 else.
        meas_node: (K,) the node of each kept measurement.
        win_node: (K,) the node of each measurement's window start (= ``meas_node`` when
            W = 0).
        Y: (K, 2) the kept measurements (u, ω).
        meas_seg: (S+1,) first kept measurement of each segment (cumulative; last = K).
        window, delay: W and d (s).
        kept: per segment, the index of its first kept measurement.
        switch: (N,) True for switch nodes.
        encoder_step: the step (s) at which the encoders read the wheel angles of a
            chair that moves in steps (a simulation; 0 for a real chair): see
            :func:`identification.model.predict`.
    """

    times: np.ndarray
    node_seg: np.ndarray
    frm: np.ndarray
    tau: np.ndarray
    ref: np.ndarray
    dtau_dd: np.ndarray
    meas_node: np.ndarray
    win_node: np.ndarray
    Y: np.ndarray
    meas_seg: np.ndarray
    window: float
    delay: float
    kept: list[int]
    switch: np.ndarray
    encoder_step: float = 0.0

    @property
    def n_nodes(self) -> int:
        return int(self.times.size)

    @property
    def n_intervals(self) -> int:
        return int(self.frm.size)

    @property
    def n_meas(self) -> int:
        return int(self.meas_node.size)

    @property
    def n_segments(self) -> int:
        return int(self.node_seg.size - 1)

    def interval_of_node(self, nodes: np.ndarray) -> np.ndarray:
        """The interval that starts at each of ``nodes`` (none at a segment's last node):
        segment s has one interval fewer than nodes, so node i starts interval i − s."""
        nodes = np.asarray(nodes, int)
        return nodes - (np.searchsorted(self.node_seg, nodes, side="right") - 1)

    def window_matrix(self) -> sp.csr_matrix:
        """(K, M) sparse A with ŷ_k = (A q)_k, q_j = ∫ x over interval j: the mean over
        the intervals from the window start to the measurement (W > 0 only)."""
        cached = self.__dict__.get("_window_matrix")
        if cached is not None:
            return cached
        first = self.interval_of_node(self.win_node)
        count = self.meas_node - self.win_node
        rows = np.repeat(np.arange(self.n_meas), count)
        offs = np.arange(rows.size) - np.repeat(np.cumsum(count) - count, count)
        cols = np.repeat(first, count) + offs
        data = np.full(rows.size, 1.0 / self.window)
        A = sp.csr_matrix((data, (rows, cols)), shape=(self.n_meas, self.n_intervals))
        self.__dict__["_window_matrix"] = A
        return A


def command_at(t_cmd: np.ndarray, u_cmd: np.ndarray, w_cmd: np.ndarray,
               t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The command in force at times ``t`` (the last with stamp ≤ t); ``ok`` false before
    the first command (the values there are nan)."""
    idx = np.searchsorted(t_cmd, np.asarray(t, float), side="right") - 1
    ok = idx >= 0
    safe = np.where(ok, idx, 0)
    return (np.where(ok, u_cmd[safe], np.nan), np.where(ok, w_cmd[safe], np.nan), ok)


def _segment_nodes(t: np.ndarray, t_cmd: np.ndarray, u_cmd: np.ndarray, w_cmd: np.ndarray,
                   window: float, delay: float, moving: bool):
    """Nodes of one segment: (times, is_switch, command index per node, meas positions,
    window-start positions, first kept measurement) or None if nothing is left."""
    # a measurement is kept when the command is known at its window start − d
    known = t - window - delay >= t_cmd[0] - MERGE_TOL
    if not known.any():
        return None
    k0 = int(np.argmax(known))
    tk = t[k0:]
    start = tk[0] - window
    end = tk[-1]
    # effective switches: commands that change the value, shifted by the delay
    change = np.r_[True, (np.diff(u_cmd) != 0) | (np.diff(w_cmd) != 0)]
    sw_idx = np.flatnonzero(change)
    sw_t = t_cmd[sw_idx] + delay
    inside = (sw_t > start) & (sw_t < end)
    sw_t, sw_idx = sw_t[inside], sw_idx[inside]
    # the command in force at the segment start
    j0 = int(np.searchsorted(t_cmd, start - delay + MERGE_TOL, side="right") - 1)
    fixed_t = np.concatenate((tk, tk - window)) if window > 0 else tk
    fixed_t = np.sort(fixed_t)
    keep = np.r_[True, np.diff(fixed_t) > MERGE_TOL]
    fixed_t = fixed_t[keep]
    if not moving and sw_t.size:
        # snap switches onto fixed nodes they coincide with (merged there)
        pos = np.clip(np.searchsorted(fixed_t, sw_t), 1, fixed_t.size - 1)
        near = np.where(np.abs(fixed_t[pos - 1] - sw_t) < np.abs(fixed_t[pos] - sw_t),
                        pos - 1, pos)
        on = np.abs(fixed_t[near] - sw_t) <= MERGE_TOL
    else:
        on = np.zeros(sw_t.size, bool)
        near = np.zeros(sw_t.size, int)
    # fixed nodes first at equal times (kind 0), then switches (kind 1)
    times = np.concatenate((fixed_t, sw_t[~on]))
    kind = np.concatenate((np.zeros(fixed_t.size, int), np.ones(int((~on).sum()), int)))
    cmd = np.concatenate((np.full(fixed_t.size, -1), sw_idx[~on]))
    if on.any():  # merged switches set the command of their fixed node
        cmd_fixed = cmd[: fixed_t.size]
        np.maximum.at(cmd_fixed, near[on], sw_idx[on])
    order = np.lexsort((kind, times))
    times, kind, cmd = times[order], kind[order], cmd[order]
    cmd = np.maximum.accumulate(np.maximum(cmd, -1))
    cmd = np.where(cmd < 0, j0, np.maximum(cmd, j0))
    meas_pos = np.searchsorted(times, tk - MERGE_TOL / 2, side="left")
    # fixed nodes sort first at equal times, so searchsorted finds them
    win_pos = (np.searchsorted(times, tk - window - MERGE_TOL / 2, side="left")
               if window > 0 else meas_pos)
    return times, kind.astype(bool), cmd, meas_pos, win_pos, k0


def build_grid(segments, window: float = 0.0, delay: float = 0.0, *,
               moving_switches: bool = False, encoder_step: float = 0.0) -> Grid:
    """The :class:`Grid` of ``segments`` (``identification.logs.Segment``) for W and d.

    ``moving_switches``: keep switch nodes apart from fixed nodes (needed when d is
    estimated; see the module docstring).
    """
    times, switch, frm, tau, ref, dtd = [], [], [], [], [], []
    meas_node, win_node, Y, node_seg, meas_seg, kept = [], [], [], [0], [0], []
    n_nodes = 0
    for seg in segments:
        t_cmd, u_cmd, w_cmd = seg.commands()
        got = _segment_nodes(np.asarray(seg.t, float), t_cmd, u_cmd, w_cmd, window, delay,
                             moving_switches)
        if got is None or got[0].size < 2:
            kept.append(len(seg))
            node_seg.append(n_nodes)
            meas_seg.append(meas_seg[-1])
            continue
        tt, kind, cmd, mpos, wpos, k0 = got
        n = tt.size
        times.append(tt)
        switch.append(kind)
        frm.append(n_nodes + np.arange(n - 1))
        tau.append(np.maximum(np.diff(tt), 0.0))
        ref.append(np.column_stack((u_cmd[cmd[:-1]], w_cmd[cmd[:-1]])))
        dtd.append(kind[1:].astype(float) - kind[:-1].astype(float))
        meas_node.append(n_nodes + mpos)
        win_node.append(n_nodes + wpos)
        Y.append(np.column_stack((seg.u[k0:], seg.w[k0:])))
        kept.append(k0)
        n_nodes += n
        node_seg.append(n_nodes)
        meas_seg.append(meas_seg[-1] + mpos.size)

    def cat(xs, shape=(0,), dtype=float):
        return np.concatenate(xs) if xs else np.zeros(shape, dtype)

    return Grid(times=cat(times), node_seg=np.array(node_seg),
                frm=cat(frm, dtype=int).astype(int), tau=cat(tau), ref=cat(ref, (0, 2)),
                dtau_dd=cat(dtd), meas_node=cat(meas_node, dtype=int).astype(int),
                win_node=cat(win_node, dtype=int).astype(int), Y=cat(Y, (0, 2)),
                meas_seg=np.array(meas_seg), window=float(window), delay=float(delay),
                kept=kept, switch=cat(switch, dtype=bool).astype(bool),
                encoder_step=float(encoder_step) if window > 0 else 0.0)
