"""NumPy oracle of the forward simulation and the objective (docs/discretisation.md).

Written independently of the C++ core so that the two can be compared number for number;
it favours being obviously the doc over being fast, but is vectorised over particles
(a leading axis) so that whole swarms can be checked. The reported constraint penalty is
the verifier's own measurement, handed in by the caller (penalty=agplan.check.verify.excess),
so that the core's is held to what the verifier checks, not to a second copy of it; the two
judges import neither each other nor the core.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .angles import wrap
from .constants import GRAVITY, TERM_KEYS
from .scenario import Limits, Margins, Scenario

__all__ = ["G", "Rollout", "control_box", "step", "simulate", "objective",
           "objective_from_states", "controls_from_states", "TERM_KEYS"]

G = GRAVITY  # m/s^2, the g of the coordinated turn
# TERM_KEYS: the terms' names are the core's (agplan.model.constants); their values here
# are computed independently.


def control_box(limits: Limits) -> np.ndarray:
    """Half-widths of the control box (a_uav, pitch_rate, yaw_rate, a_ugv, steer_rate)."""
    return np.array([limits.uav_a_max, limits.uav_pitch_rate_max, limits.uav_yaw_rate_max,
                     limits.ugv_a_max, limits.ugv_steer_rate_max])


def _clip(u, lo, hi):
    # The doc's clip: min(max(u, lo), hi), in that order (matters only if lo > hi).
    return np.minimum(np.maximum(u, lo), hi)


def step(uav_state, ugv_state, control, dt, limits: Limits):
    """One explicit-Euler step i -> i+1 of both vehicles, vectorised over leading axes.

    uav_state (..., 7) = x, y, z, v, roll, pitch, yaw; ugv_state (..., 5) = x, y, v,
    heading, steer; control (..., 5) = a_uav, pitch_rate, yaw_rate, a_ugv, steer_rate.
    Returns (uav_next, ugv_next, control_eff, roll): roll is roll_i, the coordinated-turn
    roll held over this segment, and uav_next carries it in its roll field.

    Controls are first clipped to the search box (Limits): the optimiser never leaves it,
    so this changes nothing for its controls, but it keeps a closed-loop caller's
    commands bounded. Then the doc's state-dependent clamps keep v and pitch/steer in
    their ranges.
    """
    s = np.asarray(uav_state, dtype=float)
    g = np.asarray(ugv_state, dtype=float)
    u = np.asarray(control, dtype=float)
    box = control_box(limits)
    u = _clip(u, -box, box)

    x, y, z, v, _, pitch, yaw = np.moveaxis(s, -1, 0)
    a_eff = _clip(u[..., 0], (0.0 - v) / dt, (limits.uav_v_max - v) / dt)
    q_eff = _clip(u[..., 1], (-limits.uav_pitch_max - pitch) / dt,
                  (limits.uav_pitch_max - pitch) / dt)
    r_eff = u[..., 2]
    roll = np.arctan(v * r_eff * np.cos(pitch) / G)
    uav_next = np.stack(np.broadcast_arrays(
        x + v * np.cos(pitch) * np.cos(yaw) * dt,
        y + v * np.cos(pitch) * np.sin(yaw) * dt,
        z + v * np.sin(pitch) * dt,
        v + a_eff * dt,
        roll,
        pitch + q_eff * dt,
        yaw + r_eff * dt,
    ), axis=-1)

    gx, gy, gv, heading, steer = np.moveaxis(g, -1, 0)
    ga_eff = _clip(u[..., 3], (0.0 - gv) / dt, (limits.ugv_v_max - gv) / dt)
    w_eff = _clip(u[..., 4], (-limits.ugv_steer_max - steer) / dt,
                  (limits.ugv_steer_max - steer) / dt)
    ugv_next = np.stack(np.broadcast_arrays(
        gx + gv * np.cos(heading) * dt,
        gy + gv * np.sin(heading) * dt,
        gv + ga_eff * dt,
        heading + gv * np.tan(steer) / limits.wheelbase_m * dt,
        steer + w_eff * dt,
    ), axis=-1)

    control_eff = np.stack(np.broadcast_arrays(a_eff, q_eff, r_eff, ga_eff, w_eff), axis=-1)
    return uav_next, ugv_next, control_eff, roll


@dataclass(frozen=True)
class Rollout:
    """States and effective controls of a forward simulation.

    uav ((n,) N+1, 7), ugv ((n,) N+1, 5), controls ((n,) N, 5) effective, roll_rate ((n,) N).
    """
    uav: np.ndarray
    ugv: np.ndarray
    controls: np.ndarray
    roll_rate: np.ndarray


def _as_batch(scenario: Scenario, controls):
    c = np.asarray(controls, dtype=float)
    single = c.ndim == 2
    if single:
        c = c[None]
    if c.ndim != 3 or c.shape[1:] != (scenario.N, 5):
        raise ValueError(f"controls must have shape (N, 5) or (n, N, 5) with N = "
                         f"scenario.N = {scenario.N}, got {np.shape(controls)}")
    return c, single


def _start_states(scenario: Scenario, n: int):
    psi0 = 0.0 if scenario.heading_uav is None else float(scenario.heading_uav)
    theta0 = 0.0 if scenario.heading_ugv is None else float(scenario.heading_ugv)
    x0, y0, z0 = (float(v) for v in scenario.start_uav)
    gx0, gy0 = (float(v) for v in scenario.start_ugv[:2])
    s0 = np.array([x0, y0, z0, float(scenario.speed_uav), 0.0, float(scenario.pitch_uav), psi0])
    g0 = np.array([gx0, gy0, float(scenario.speed_ugv), theta0, float(scenario.steer_ugv)])
    return np.broadcast_to(s0, (n, 7)), np.broadcast_to(g0, (n, 5))


def _simulate_batch(scenario: Scenario, c: np.ndarray) -> Rollout:
    n, N, _ = c.shape
    dt, limits = float(scenario.dt), scenario.limits
    uav = np.empty((n, N + 1, 7))
    ugv = np.empty((n, N + 1, 5))
    eff = np.empty((n, N, 5))
    roll = np.empty((n, N))
    uav[:, 0], ugv[:, 0] = _start_states(scenario, n)
    for i in range(N):
        uav[:, i + 1], ugv[:, i + 1], eff[:, i], roll[:, i] = step(
            uav[:, i], ugv[:, i], c[:, i], dt, limits)
    # State i carries roll_i (held over segment i); the last state keeps roll_{N-1}.
    uav[:, :N, 4] = roll
    uav[:, N, 4] = roll[:, N - 1]
    roll_rate = np.diff(roll, axis=1, prepend=0.0) / dt  # roll_{-1} = 0
    return Rollout(uav, ugv, eff, roll_rate)


def simulate(world, scenario: Scenario, controls) -> Rollout:
    """Forward simulation from the scenario's start (None headings read as 0.0).

    controls (N, 5) or (n, N, 5) commanded; the leading axis of every output is dropped
    when the input was 2-D. `world` is unused (the kinematics do not see the terrain); it
    is taken so that simulate and objective have the same signature.
    """
    if scenario.N < 1:
        raise ValueError(f"scenario.N must be >= 1, got {scenario.N}")
    c, single = _as_batch(scenario, controls)
    r = _simulate_batch(scenario, c)
    if single:
        return Rollout(r.uav[0], r.ugv[0], r.controls[0], r.roll_rate[0])
    return r


def _lookup(fn, x, y):
    """Call a world lookup on flat arrays and give the result back in x's shape."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    out = np.asarray(fn(x.ravel(), y.ravel()), dtype=float)
    return out.reshape(x.shape)


def _measured_penalty(world, scenario: Scenario, r: Rollout, margins: Margins,
                      lateral_limits: bool, measure) -> np.ndarray:
    # The reported penalty: every bound as `measure` (the verifier's excess) finds it,
    # summed per particle.
    return np.array([sum(measure(world, scenario, u, g, margins=margins,
                                 lateral_limits=lateral_limits).values())
                     for u, g in zip(r.uav, r.ugv)])


def _terms(world, scenario: Scenario, r: Rollout, margins: Margins, lateral_limits: bool,
           penalty):
    if penalty != "optimiser" and not callable(penalty):
        raise ValueError(f"penalty must be 'optimiser' or the verifier's measure "
                         f"(agplan.check.verify.excess), got {penalty!r}")
    lim, w = scenario.limits, scenario.weights
    s, g = r.uav[:, 1:], r.ugv[:, 1:]          # states i = 1..N
    goal_uav = np.asarray(scenario.goal_uav, dtype=float)[:3]
    goal_ugv = np.asarray(scenario.goal_ugv, dtype=float)[:2]

    h = s[..., 2] - _lookup(world.height, g[..., 0], g[..., 1])   # over the ground under the UGV
    a, q, rr = r.controls[..., 0], r.controls[..., 1], r.controls[..., 2]
    ga, gw = r.controls[..., 3], r.controls[..., 4]
    t = {}
    t["F_UAV_H"] = np.sum((h - (lim.h_min_m + lim.h_max_m) / 2) ** 2, axis=1)
    t["F_UAV_E"] = np.sum(a ** 2 + r.roll_rate ** 2 + q ** 2 + rr ** 2, axis=1)
    t["F_UAV_D"] = np.sum(np.linalg.norm(s[..., :3] - goal_uav, axis=-1), axis=1)
    t["F_UGV_E"] = np.sum(ga ** 2 + gw ** 2, axis=1)
    t["F_UGV_D"] = np.sum(np.linalg.norm(g[..., :2] - goal_ugv, axis=-1), axis=1)
    tw = scenario.terminal_weight
    t["punish_uav"] = tw * np.linalg.norm(r.uav[:, -1, :3] - goal_uav, axis=-1)
    t["punish_ugv"] = tw * np.linalg.norm(r.ugv[:, -1, :2] - goal_ugv, axis=-1)

    if callable(penalty):
        t["punish_constraints"] = scenario.penalty_weight * _measured_penalty(
            world, scenario, r, margins, lateral_limits, penalty)
        return _total(scenario, t)
    # The optimiser's penalty: metres (or m/s^2, rad) of violation at the states 1..N,
    # no-fly zones through the SDF grid.
    zero = 0.0
    band = (np.maximum(zero, lim.h_min_m + margins.band - h)
            + np.maximum(zero, h - (lim.h_max_m - margins.band)))
    uav_clr = np.maximum(zero, lim.uav_clearance_m + margins.clearance
                         - (s[..., 2] - _lookup(world.height, s[..., 0], s[..., 1])))
    ugv_clr = np.maximum(zero, lim.ugv_clearance_m + margins.clearance
                         - _lookup(world.clearance, g[..., 0], g[..., 1]))
    nofly = np.maximum(zero, margins.nofly - _lookup(world.nofly_sdf, s[..., 0], s[..., 1]))
    dist = np.sqrt((s[..., 0] - g[..., 0]) ** 2 + (s[..., 1] - g[..., 1]) ** 2 + h ** 2)
    link = np.maximum(zero, dist - (lim.link_max_m - margins.link))
    per_state = band + uav_clr + ugv_clr + nofly + link
    total = np.sum(per_state, axis=1)
    if lateral_limits:
        lat = np.maximum(zero, g[..., 2] ** 2 * np.abs(np.tan(g[..., 4])) / lim.wheelbase_m
                         - (lim.ugv_lat_acc_max - margins.lat))
        roll = r.uav[:, :-1, 4]                  # roll_i of segments i = 0..N-1
        bank = np.maximum(zero, np.abs(roll) - (lim.uav_bank_max - margins.bank))
        total = total + np.sum(lat, axis=1) + np.sum(bank, axis=1)
    t["punish_constraints"] = scenario.penalty_weight * total
    return _total(scenario, t)


def _total(scenario: Scenario, t: dict) -> dict:
    w = scenario.weights
    t["F"] = (w.b1 * t["F_UAV_H"] + w.b2 * t["F_UAV_E"] + w.b3 * t["F_UAV_D"]
              + w.b4 * t["F_UGV_E"] + w.b5 * t["F_UGV_D"]
              + t["punish_uav"] + t["punish_ugv"] + t["punish_constraints"])
    t["F_plain_sum"] = t["F_UAV_H"] + t["F_UAV_E"] + t["F_UAV_D"] + t["F_UGV_E"] + t["F_UGV_D"]
    return {k: t[k] for k in TERM_KEYS}


def objective(world, scenario: Scenario, controls, margins: Margins = Margins.zero(),
              lateral_limits: bool = True, penalty="optimiser") -> dict:
    """F and its terms (docs/discretisation.md) of controls (N, 5) or (n, N, 5).

    Returns a dict keyed by TERM_KEYS of (n,) float arrays, or of floats for 2-D input.
    `lateral_limits=False` drops the lateral-acceleration and bank penalties (the paper's
    exact setting). `penalty="optimiser"` is the penalty the optimiser's kernel computes
    (the core's optimiser_terms); `penalty=agplan.check.verify.excess` the reported one
    (the core's terms), every bound as agplan.verify() checks it (world must then be an
    agplan World). Any function of excess()'s signature returning per-code sums will do.
    """
    c, single = _as_batch(scenario, controls)
    r = _simulate_batch(scenario, c)
    terms = _terms(world, scenario, r, margins, lateral_limits, penalty)
    if single:
        return {k: float(v[0]) for k, v in terms.items()}
    return terms


def controls_from_states(scenario: Scenario, uav, ugv):
    """The effective controls (N, 5) and roll rates (N,) of a state sequence, by finite
    differences (the inverse of step() on a trajectory it produced), clipped to the
    control box. The yaw and heading differences are wrapped to [-pi, pi)."""
    s = np.asarray(uav, dtype=float)
    g = np.asarray(ugv, dtype=float)
    dt = float(scenario.dt)
    u = np.stack([np.diff(s[:, 3]), np.diff(s[:, 5]), wrap(np.diff(s[:, 6])),
                  np.diff(g[:, 2]), np.diff(g[:, 4])], axis=1) / dt
    box = control_box(scenario.limits)
    roll = s[:-1, 4]
    roll_rate = np.diff(roll, prepend=0.0) / dt   # roll_{-1} = 0, as in simulate
    return _clip(u, -box, box), roll_rate


def objective_from_states(world, scenario: Scenario, uav, ugv,
                          margins: Margins = Margins.zero(), lateral_limits: bool = True, *,
                          penalty):
    """(controls (N, 5), objective dict keyed by TERM_KEYS) of finished states uav
    (N+1, 7), ugv (N+1, 5): Eq. 3 with the controls recovered by controls_from_states,
    the oracle of the core's evaluate_states when `penalty` is agplan.check.verify.excess
    (the reported penalty; "optimiser" as in objective()). On the states of simulate() it
    gives objective() of their controls, same penalty."""
    s = np.asarray(uav, dtype=float)
    g = np.asarray(ugv, dtype=float)
    if s.ndim != 2 or s.shape[1] != 7 or g.shape != (len(s), 5) or len(s) != scenario.N + 1:
        raise ValueError(f"uav must be (N+1, 7) and ugv (N+1, 5) with N = scenario.N = "
                         f"{scenario.N}, got {s.shape} and {g.shape}")
    controls, roll_rate = controls_from_states(scenario, s, g)
    r = Rollout(s[None], g[None], controls[None], roll_rate[None])
    terms = _terms(world, scenario, r, margins, lateral_limits, penalty)
    return controls, {k: float(v[0]) for k, v in terms.items()}
