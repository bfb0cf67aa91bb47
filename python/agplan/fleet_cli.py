"""The command line's fleet parts: `agplan plan --scenario FLEET.yaml`, `agplan verify DIR`
and `agplan plot DIR` on a fleet result folder. Exit codes as the rest of agplan's."""
from __future__ import annotations

import sys

__all__ = ["plan_fleet_command", "verify_fleet_dir", "print_fleet_summary"]


def plan_fleet_command(args, token, fleet, world, *, t_origin, world_s=0.0) -> int:
    """Plan `fleet` with the run settings of `args` (already merged with the file's).
    t_origin: when the command started (perf_counter()); world_s: loading the file."""
    import time
    startup_s = time.perf_counter() - t_origin
    from .cli import _check_planner_flags, _parse_options, _write_run
    from .fleet_plan import plan_fleet
    from .report.fleet_results import write_fleet_files
    from .report.results import check_out_dir
    check_out_dir(args.out, args.force, "--out")
    run = _check_planner_flags(args)
    options = _parse_options(args.option)
    if args.encoding is not None:
        options["encoding"] = args.encoding
    if args.weights is not None:
        from .model.scenario import Weights
        fleet = fleet.with_(weights=Weights.from_sequence(args.weights))
    res = plan_fleet(fleet, world, planner=args.planner, seed=args.seed,
                     lateral_limits=not args.no_lateral_limits, smooth=not args.no_smooth,
                     progress=None if not args.quiet else False, options=options,
                     polish=args.polish, polish_time_limit_s=args.polish_time_limit,
                     cancel=token, **run)
    return _write_run(args, token, res, write_fleet_files, res.world, print_fleet_summary,
                      t_origin=t_origin, startup_s=startup_s, world_s=world_s, fleet=True)


def print_fleet_summary(res, limit: int = 10) -> None:
    print(f"  planner / seed      {res.planner} / {res.seed}")
    print(f"  status / feasible   {res.status} / {res.feasible}")
    print(f"  F (fleet)           {res.objective['F']:.1f}")
    fm = res.fleet_metrics
    for key in ("min_uav_separation_m", "min_ugv_separation_m", "max_fleet_link_m"):
        if fm.get(key) is not None:
            print(f"  {key:<19} {fm[key]:.2f} m")
    for c in res.coordination:
        m = res.metrics[c["uav"]]
        arr = m.get("arrival_time_s")
        print(f"  {c['uav']}/{c['ugv']}: {c['how']}; UAV arrives "
              f"{'never' if arr is None else f'at {arr:.1f} s'}")
    print(f"  runtime total       {res.runtime_s['total']:.2f} s")
    for v in res.violations[:limit]:
        print(f"  violation: {v.message}")
    if len(res.violations) > limit:
        print(f"  ... and {len(res.violations) - limit} more violation(s); `agplan verify DIR` "
              f"lists them all")


def verify_fleet_dir(run_dir, world=None) -> int:
    """`agplan verify DIR` on a fleet folder: every vehicle from vehicles/*.csv."""
    from .check.fleet_verify import verify_fleet
    from .cli import EXIT_FEASIBLE, EXIT_INFEASIBLE
    from .report.fleet_results import load_fleet_result
    from .report.results import load_world_for
    doc, fleet, states = load_fleet_result(run_dir)
    if world is None:
        world = load_world_for(doc)
    settings = doc.get("settings") or {}
    lateral = settings.get("lateral_limits", True) if isinstance(settings, dict) else True
    if not isinstance(lateral, bool):
        raise ValueError(f"{run_dir}/result.json: settings.lateral_limits must be true or "
                         f"false, got {lateral!r}")
    violations = verify_fleet(world, fleet, states, lateral_limits=lateral)
    if violations:
        print(f"{run_dir}: INFEASIBLE, {len(violations)} violation(s)")
        for v in violations:
            print(f"  {v.message}")
        return EXIT_INFEASIBLE
    print(f"{run_dir}: feasible ({len(fleet.vehicles)} vehicles, {fleet.N} steps checked, "
          f"with the segments between them)")
    return EXIT_FEASIBLE
