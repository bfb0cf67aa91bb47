"""APSO, the paper's first baseline (Sec. 5.5, after Huang et al. [41]): A* finds the UGV's
road path, cooperative key waypoints are picked along it for both vehicles, and a standard
PSO optimises each segment between adjacent key points under the same kinematics,
constraints and five sub-objectives as AIWPSO.

Key-point rule (options in PlanContext.options):
  1. The A* cell path (drivable cells with EDT >= UGV clearance + `astar_margin_m`, the
     margin halved while that cuts the road) is smoothed inside the corridor and
     resampled every metre.
  2. Sharp turns: where the path's direction changes by more than `turn_deg` between
     15 m behind and 15 m ahead, the apex (largest change) of each such bend is a key
     point; apexes closer than `min_gap_m` to another key point or an end are dropped.
  3. Gaps longer than `key_spacing_m` are split evenly, so no segment is longer.
  4. The UAV's key point at the same moment: the UGV's key point pushed round the no-fly
     zones (guided.uav_reference_path), at the middle of the height band over the ground
     under the UGV, raised to keep 5 m over the terrain below it, and pulled toward the
     UGV if the 70 m link needs it. The last key points are the goals.

Per-segment budget: each segment is a stretch of the A* road with its own route
(planners/route.py: speed limit, free widths, the UAV's corridor) from one key point to
the next. Its horizon N_k is the time the route's speed profile needs over the stretch:
the tracker's rollout at the route's own limit, from rest at the segment's start to rest
on its key point (the closed-loop tracker of docs/tracker.md stops on every goal it is
given); the N - sum N_k steps left over are shared in proportion to N_k. Every segment
gets the run's particles n and iterations K, so the whole run costs about the K n N step
evaluations of one AIWPSO run on the full horizon (docs/model.md §5).

Encoding (option `encoding`): "tracker" (default) searches each segment's knots along its
route like the swarm planners do; "controls" is the paper's per-step encoding, seeded by
pure pursuit along the road.

Each segment starts from the exact end state of the previous one (positions, speeds,
headings, pitch, steering); the segments' controls are concatenated into one (N, 5)
sequence, which plan() re-simulates and verifies like any other planner's.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from .. import _core, planners
from ..model.fields import checked, unknown_keys
from ..model.scenario import Scenario
from ..model.status import Status
from ..world.roads import resample, smooth_within
from .. import interrupts
from .guided import guided_plan, uav_reference_path
from .route import build_route_from_path, core_route
from .swarm import (SWARM_OPTIONS, TRACKER_OPTIONS, centreline_knots, swarm_options,
                    tracker_seeds)

@dataclass
class ApsoOptions:
    """APSO's options (plan(options=...), --option KEY=VALUE); see the key-point rule."""
    key_spacing_m: float = 300.0   # longest segment along the road (each key point is a stop)
    turn_deg: float = 45.0         # direction change over 30 m that makes a bend a key point
    min_gap_m: float = 40.0        # closest two key points may be along the road
    min_steps: int = 10            # fewest steps of any segment
    astar_margin_m: float = 4.0    # A* corridor: EDT >= UGV clearance + this (halved if cut off)

    def validate(self) -> None:
        # A bad value is bad input, not an infeasible problem.
        checked("key_spacing_m", self.key_spacing_m, "number", above=0, finite=True)
        checked("turn_deg", self.turn_deg, "number", above=0, below=180)
        checked("min_gap_m", self.min_gap_m, "number", above=0, finite=True)
        checked("min_steps", self.min_steps, "integer", minimum=1)
        checked("astar_margin_m", self.astar_margin_m, "number", minimum=0, finite=True)

OPTIONS = tuple(f.name for f in fields(ApsoOptions))
_TURN_HALF_M = 15
# cruise speeds of a segment's guided seeds, as multiples of the mean speed it needs
_SPEED_SCALES = (0.9, 1.05, 1.2, 1.4, 1.7, 2.0)
# scales of a route's own speed limit at which a segment's horizon is measured
_TRACK_SCALES = (1.0, 0.85, 0.7)


# The segments' swarm: its encoding, coefficients and the tracker's knots (swarm.py).
SEGMENT_OPTIONS = ("encoding",) + SWARM_OPTIONS + TRACKER_OPTIONS


def _options(ctx):
    """(APSO's own options as a dict, the segments' swarm options)."""
    unknown_keys(ctx.options, OPTIONS + SEGMENT_OPTIONS, "apso option ")
    own = {k: v for k, v in ctx.options.items() if k in OPTIONS}
    rest = {k: v for k, v in ctx.options.items() if k not in OPTIONS}
    return asdict(planners.apply_options("apso", own, ApsoOptions(), OPTIONS)), rest


def astar_road(world, sc: Scenario, margin_m: float):
    """The UGV's A* path from start to goal, smoothed within its corridor and resampled
    every metre; (path (k, 2), A* length m) or (None, message).

    The corridor is EDT >= clearance + margin_m, halving the margin down to the bare bound
    where it leaves no path: a shortest path hugs the inside of every bend, and on the
    bare bound those bends are tighter than a vehicle at speed can follow."""
    cw = planners.core_world(world)
    clr = sc.limits.ugv_clearance_m
    margins = [float(margin_m)]
    while margins[-1] > 0.25:
        margins.append(margins[-1] / 2)
    margins.append(0.0)
    for m in margins:
        res = _core.astar_ugv(cw, tuple(map(float, sc.start_ugv[:2])),
                              tuple(map(float, sc.goal_ugv[:2])), clr + m)
        if Status.of(res.status) is Status.solved:
            break
    else:
        return None, f"A*: {res.message}"
    P = np.vstack([np.asarray(sc.start_ugv[:2], float), np.asarray(res.path)[1:-1],
                   np.asarray(sc.goal_ugv[:2], float)])
    raw = resample(P, 1.0)
    if len(raw) >= 3:
        allowed = np.asarray(world.edt_grid) >= clr + 0.5 * m
        raw = smooth_within(world, raw, allowed, clr + 0.25 * m, 10, 1.0)
    return raw, float(res.length_m)


def key_indices(road: np.ndarray, opts: dict) -> list:
    """Indices into `road` (1 m spacing) of the key points after the start; the last is
    the goal. See the module docstring for the rule."""
    n = len(road)
    d = np.diff(road, axis=0)
    ang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ang = np.append(ang, ang[-1])
    half = _TURN_HALF_M
    turn = np.zeros(n)
    if n > 2 * half:
        turn[half:n - half] = np.abs(ang[2 * half:] - ang[:n - 2 * half])
    gap = float(opts["min_gap_m"])
    keys = [0, n - 1]
    sharp = turn > math.radians(float(opts["turn_deg"]))
    for j in sorted(np.flatnonzero(sharp), key=lambda j: (-turn[j], j)):
        if all(abs(j - k) >= gap for k in keys):
            keys.append(int(j))
    keys.sort()
    out = [0]
    spacing = float(opts["key_spacing_m"])
    for a, b in zip(keys[:-1], keys[1:]):
        parts = max(1, math.ceil((b - a) / spacing - 1e-9))
        out.extend(int(round(a + (b - a) * t / parts)) for t in range(1, parts + 1))
    return out[1:]


def split_steps(lengths, N: int, min_steps: int) -> list:
    """Steps per segment proportional to `lengths`, each >= min_steps, summing to N
    (largest remainders first; ties to the earlier segment)."""
    share = np.asarray(lengths, float) / max(float(np.sum(lengths)), 1e-12) * N
    n = np.maximum(np.floor(share), min_steps).astype(int)
    while n.sum() < N:
        n[int(np.argmax(share - n))] += 1
    while n.sum() > N:
        over = np.where(n > min_steps, n - share, -np.inf)
        n[int(np.argmax(over))] -= 1
    return n.tolist()


def uav_key_points(world, sc: Scenario, road, idx, qpath, margins) -> np.ndarray:
    """UAV key points (len(idx), 3) for the UGV's key points road[idx] (the last is the
    goal); raises ValueError naming the key point that cannot satisfy the rules."""
    L = sc.limits
    z_mid = 0.5 * (L.h_min_m + L.h_max_m)
    out = []
    for j, i in enumerate(idx):
        g = road[i]
        if j == len(idx) - 1:
            out.append(np.asarray(sc.goal_uav, float)[:3])
            continue
        ground = float(world.height(g[0], g[1]))
        q = np.array(qpath[i], float)
        z = ground + z_mid
        for _ in range(20):
            z = max(z, float(world.height(q[0], q[1])) + L.uav_clearance_m + 3.0)
            h = z - ground
            horiz = float(np.hypot(*(q - g)))
            room = (L.link_max_m - 2.0) ** 2 - h * h
            if room > 0 and horiz <= math.sqrt(room):
                break
            q = g + 0.8 * (q - g)          # pull toward the UGV until the link holds
        h = z - ground
        if not (L.h_min_m + margins.band < h < L.h_max_m - margins.band):
            raise ValueError(f"UAV key point {j} over UGV key point {g.round(1).tolist()} "
                             f"needs {h:.1f} m over the ground, outside the band")
        if float(world.nofly_sdf(q[0], q[1])) < margins.nofly + 1.0:
            raise ValueError(f"UAV key point {j} at {q.round(1).tolist()} is too near a no-fly zone")
        out.append(np.array([q[0], q[1], z]))
    return np.array(out)


def _segment_scenario(sc: Scenario, uav_state, ugv_state, goal_uav, goal_ugv, N: int) -> Scenario:
    L = sc.limits
    u, g = np.asarray(uav_state, float), np.asarray(ugv_state, float)
    return sc.with_(start_uav=tuple(u[:3]), start_ugv=tuple(g[:2]),
                    goal_uav=tuple(map(float, goal_uav)), goal_ugv=tuple(map(float, goal_ugv)),
                    N=int(N), heading_uav=float(u[6]), heading_ugv=float(g[3]),
                    # float round-off may put a bound's value a hair outside it
                    speed_uav=float(np.clip(u[3], 0.0, L.uav_v_max)),
                    pitch_uav=float(np.clip(u[5], -L.uav_pitch_max, L.uav_pitch_max)),
                    speed_ugv=float(np.clip(g[2], 0.0, L.ugv_v_max)),
                    steer_ugv=float(np.clip(g[4], -L.ugv_steer_max, L.ugv_steer_max)))


def _segment_seeds(ctx, seg: Scenario, track: Scenario, road_piece, q_piece, seg_length: float,
                   k: int, last: bool) -> list:
    """Guided seeds of one segment: pure pursuit along the A* road (the UAV along its
    no-fly detour) from the segment's start state. Inner segments track on through the
    key point to the next one (`track`'s goal) at several cruise speeds around the one that
    covers the segment in its steps, so the seeds pass the key point near the segment's
    end without stopping there; the last segment stops on the goal."""
    blend = max(5.0, min(60.0, 0.3 * seg_length))
    mean = seg_length / (seg.N * seg.dt)
    base = []
    for s in _SPEED_SCALES:
        c = min(max(mean * s, 2.0), 0.95 * seg.limits.ugv_v_max)
        try:
            base.append(guided_plan(ctx.world, track, cruise=c,
                                    max_cruise=40.0 if last else c, road=road_piece,
                                    uav_path=q_piece, blend_m=blend).controls)
        except ValueError:
            continue
    if not base:
        return []
    n_seed = max(1, int(round(ctx.guided_fraction * ctx.particles)))
    return planners.jittered_seeds(base, n_seed, np.random.default_rng([ctx.seed, k]), seg.limits)


def _seed_of(seed: int, k: int) -> int:
    return int(np.random.SeedSequence([seed, k]).generate_state(1, np.uint64)[0])


def _summed_history(histories) -> np.ndarray:
    """Sum over segments of each segment's best cost after init and each iteration (a
    segment that stopped early keeps its last value): never increases."""
    m = max(len(h) for h in histories)
    return np.sum([np.concatenate([h, np.full(m - len(h), h[-1])]) for h in histories], axis=0)


def _stretch_scenario(sc: Scenario, road, bounds, keys_ugv, keys_uav, k: int) -> Scenario:
    """Segment k's scenario as the route and the horizon see it: from rest on key point
    k - 1 (the scenario's start for k = 0), heading along the road, to key point k."""
    goals = dict(goal_uav=tuple(map(float, keys_uav[k])), goal_ugv=tuple(map(float, keys_ugv[k])))
    if k == 0:
        return sc.with_(**goals)
    a = bounds[k]
    d = road[min(a + 3, len(road) - 1)] - road[a]
    head = float(np.arctan2(d[1], d[0]))
    return sc.with_(start_uav=tuple(map(float, keys_uav[k - 1])),
                    start_ugv=tuple(map(float, keys_ugv[k - 1])), **goals, heading_uav=head, heading_ugv=head, speed_uav=0.0, pitch_uav=0.0,
                    speed_ugv=0.0, steer_ugv=0.0)


def _stretch(road, bounds, start_xy, goal_xy, k: int) -> np.ndarray:
    piece = np.array(road[bounds[k]:bounds[k + 1] + 1], dtype=float)
    piece[0], piece[-1] = start_xy, goal_xy
    return piece


def tracking_steps(world, seg: Scenario, route, croute, tracker, margins) -> int:
    """Steps the tracker needs to go from `seg`'s start to rest on both goals along the
    route's own speed profile on the centreline: the time that profile needs over the
    stretch (the later of the two vehicles), the fastest of a few scales of it that
    arrives without a constraint penalty (else the fastest that arrives)."""
    t_est = float(np.sum(route.ds / np.maximum(route.v_limit, 0.5)))
    seg = seg.with_(N=int(3 * t_est / seg.dt) + 200)
    cw, csc = planners.core_world(world), planners.core_scenario(seg)
    best, fallback = seg.N, seg.N
    for scale in _TRACK_SCALES:
        roll = _core.simulate_tracker(cw, csc, croute, tracker,
                                      centreline_knots(tracker, seg, margins, scale))
        far_ugv = np.hypot(*(np.asarray(roll["ugv"])[:, :2] - np.asarray(seg.goal_ugv)[:2]).T) > 1e-3
        far_uav = np.linalg.norm(np.asarray(roll["uav"])[:, :3] - np.asarray(seg.goal_uav)[:3],
                                 axis=1) > 1e-3
        arrival = max(int(np.flatnonzero(f)[-1]) + 1 if f.any() else 0 for f in (far_ugv, far_uav))
        fallback = min(fallback, arrival)
        if roll["terms"]["punish_constraints"] == 0.0:
            best = min(best, arrival)
    # None clean: the swarm has to find the clean line; give it the fastest arrival's time.
    return max(1, best if best < seg.N else fallback)


def plan_apso(ctx) -> planners.RawPlan:
    t0 = time.perf_counter()
    opts, seg_opts = _options(ctx)
    sc = ctx.scenario
    # The segments' swarm config (options checked before any search): PSO, fixed inertia.
    swarm = swarm_options("apso", replace(ctx, options=seg_opts),
                          planners.swarm_config(ctx, adaptive=False))
    tracker_enc = swarm.encoding == _core.Encoding.tracker
    road, info = astar_road(ctx.world, sc, float(opts["astar_margin_m"]))
    if road is None:
        return planners.RawPlan(status=Status.no_solution, message=info, runtime_s=time.perf_counter() - t0)
    astar_len = info
    try:
        if len(road) < 3:
            raise ValueError("start and goal are less than 2 m apart along the road")
        z_mid = 0.5 * (sc.limits.h_min_m + sc.limits.h_max_m)
        qpath = uav_reference_path(ctx.world, road, z_mid)[0]
        idx = key_indices(road, opts)
        max_segments = max(1, sc.N // int(opts["min_steps"]))
        if len(idx) > max_segments:   # a short horizon: fewer, evenly spaced key points
            idx = [int(round((len(road) - 1) * t / max_segments)) for t in range(1, max_segments + 1)]
        keys_uav = uav_key_points(ctx.world, sc, road, idx, qpath, ctx.margins)
        keys_ugv = road[idx].copy()
        keys_ugv[-1] = np.asarray(sc.goal_ugv, float)[:2]
        bounds = [0] + list(idx)
        # Each stretch's route, and the steps its speed profile needs.
        routes, need = [], []
        for k in range(len(idx)):
            st = _stretch_scenario(sc, road, bounds, keys_ugv, keys_uav, k)
            r = build_route_from_path(ctx.world, st, _stretch(road, bounds, st.start_ugv[:2],
                                                              keys_ugv[k], k))
            cr = core_route(r)
            routes.append(cr)
            need.append(tracking_steps(ctx.world, st, r, cr, swarm.tracker, ctx.margins))
    except ValueError as e:
        return planners.RawPlan(status=Status.no_solution, message=f"apso key points: {e}",
                                runtime_s=time.perf_counter() - t0)
    steps = split_steps(need, sc.N, min(int(opts["min_steps"]), sc.N // len(idx)))

    cw, cm = planners.core_world(ctx.world), planners.core_margins(ctx.margins)
    deadline = t0 + ctx.time_limit

    def run_segments(prog):
        uav = np.array([*map(float, sc.start_uav[:3]), sc.speed_uav, 0.0, sc.pitch_uav, sc.heading_uav])
        ugv = np.array([*map(float, sc.start_ugv[:2]), sc.speed_ugv, sc.heading_ugv, sc.steer_ugv])
        controls, segs = [], []
        left = sc.N
        for k, n_k in enumerate(steps):
            seg = _segment_scenario(sc, uav, ugv, keys_uav[k], keys_ugv[k], n_k)
            seed_k = _seed_of(ctx.seed, k)
            initial = []
            if ctx.init == "guided" and not prog.cancelled and tracker_enc:
                initial = tracker_seeds(replace(ctx, scenario=seg, seed=seed_k), swarm, ctx.particles)
            elif ctx.init == "guided" and not prog.cancelled:
                last = k == len(steps) - 1
                a, b = bounds[k], bounds[min(k + 2, len(bounds) - 1)]
                # From the road point after the one nearest the UGV: the last segment may
                # have ended past its key point, and a piece that first runs back to it
                # starts the tracker's route with a U-turn.
                j = a + 1 + int(np.argmin(np.hypot(*(road[a + 1:b + 1] - ugv[:2]).T)))
                piece = np.vstack([ugv[:2], road[j + 1:b + 1]])
                qpiece = np.vstack([uav[:2], qpath[j + 1:b + 1]])
                j = min(k + 1, len(steps) - 1)
                track = seg.with_(goal_uav=tuple(map(float, keys_uav[j])),
                                  goal_ugv=tuple(map(float, keys_ugv[j])))
                initial = _segment_seeds(ctx, seg, track, piece, qpiece,
                                         float(bounds[k + 1] - bounds[k]), k, last)
            cfg = swarm_options("apso", replace(ctx, options=seg_opts),
                                planners.swarm_config(ctx, adaptive=False))
            cfg.seed = seed_k
            remaining = deadline - time.perf_counter()
            limit = math.inf if math.isinf(remaining) else max(0.0, remaining) * n_k / left
            out = _core.SwarmPlanner(cfg).plan(cw, planners.core_scenario(seg), cm, initial,
                                              limit, prog, routes[k] if tracker_enc else None)
            status = Status.of(out.status)
            if not status.has_plan:
                return controls, segs, status, out.message
            u = np.asarray(out.controls)
            rollout = _core.simulate(cw, planners.core_scenario(seg), u, _core.Margins.zero())
            uav, ugv = np.asarray(rollout["uav"])[-1], np.asarray(rollout["ugv"])[-1]
            controls.append(u)
            segs.append({"status": status, "steps": int(n_k), "tracking_steps": int(need[k]),
                         "iterations": int(out.iterations),
                         "evaluations": int(out.evaluations), "guided_seeds": len(initial),
                         "best_cost": float(out.best_cost), "history": np.asarray(out.history),
                         "miss_ugv_m": float(np.hypot(*(ugv[:2] - keys_ugv[k]))),
                         "miss_uav_m": float(np.linalg.norm(uav[:3] - keys_uav[k]))})
            left -= n_k
        return controls, segs, None, ""

    interrupts.phase("optimising")
    controls, segs, failed, msg = planners.run_interruptible(
        run_segments, ctx.iterations, ctx.progress, desc="apso segment")
    settings = {"key_spacing_m": opts["key_spacing_m"], "turn_deg": opts["turn_deg"],
                "min_gap_m": opts["min_gap_m"], "astar_margin_m": opts["astar_margin_m"],
                "encoding": "tracker" if tracker_enc else "controls",
                "segments": len(steps), "segment_steps": steps, "tracking_steps": need,
                "particles_per_segment": ctx.particles, "iterations_per_segment": ctx.iterations,
                "w_fixed": swarm.w_fixed, "c1": swarm.c1, "c2": swarm.c2,
                "history": "sum over segments of each segment's best cost",
                "kernel": _core.kernel_isa()}
    if tracker_enc:
        settings.update({k: getattr(swarm.tracker, k) for k in TRACKER_OPTIONS})
    extra = {"apso": {
        "astar_length_m": astar_len,
        "key_points_ugv": keys_ugv, "key_points_uav": keys_uav,
        "segments": [{k: v for k, v in s.items() if k != "history"} for s in segs]}}
    runtime = time.perf_counter() - t0
    if failed is not None:
        return planners.RawPlan(status=failed, message=f"apso segment {len(segs)}: {msg}",
                                runtime_s=runtime, settings=settings, extra=extra)
    statuses = [s["status"] for s in segs]
    status = next((s for s in (Status.interrupted, Status.timeout) if s in statuses),
                  Status.solved)
    return planners.RawPlan(
        status=status, controls=np.vstack(controls),
        history=_summed_history([s["history"] for s in segs]),
        iterations=int(max(s["iterations"] for s in segs)),
        evaluations=int(sum(s["evaluations"] for s in segs)), runtime_s=runtime,
        message=f"{len(segs)} segments; history is the sum of the segments' best costs",
        settings=settings, extra=extra)


planners.register("apso", plan_apso)
