"""CMA-ES on the tracker encoding (planners/cmaes.py): repeatable on one thread or two,
never worse than where it starts, and its options checked by name."""
import numpy as np
import pytest

import agplan
from agplan import _core
from agplan.model.bridge import core_scenario, core_world
from agplan.planners.guided import resolve_headings
from agplan.planners.swarm import centreline_knots, route_for
from agplan.scenario import experiment

SMALL = dict(planner="cmaes", iterations=6, progress=False, smooth=False,
             options={"popsize": 24})


def test_same_seed_same_plan_on_one_thread_or_two(world):
    one = agplan.plan(experiment(1), world, seed=5, threads=1, **SMALL)
    two = agplan.plan(experiment(1), world, seed=5, threads=2, **SMALL)
    np.testing.assert_array_equal(one.controls, two.controls)
    assert one.settings["evaluations"] == 6 * 24 + 1


def test_never_worse_than_its_start_and_history_falls(world):
    # 20 generations: enough to improve on its start (6 are not, from this seed).
    res = agplan.plan(experiment(1), world, seed=2, **dict(SMALL, iterations=20))
    sc = resolve_headings(world, experiment(1))
    tracker = _core.TrackerConfig()
    tracker.knots = 32
    start = _core.simulate_tracker(core_world(world), core_scenario(sc), route_for(world, sc)[1],
                                   tracker, centreline_knots(tracker, sc, agplan.Margins()),
                                   _core.Margins.zero())["terms"]["F"]
    h = np.asarray(res.history)
    # Best so far by construction; that it fell at all is the search's doing.
    assert len(h) == 21 and np.all(np.diff(h) <= 0) and h[-1] < 0.95 * h[0]
    assert res.raw["objective"]["F"] <= start
    assert res.raw["objective"]["F"] == pytest.approx(h[-1], rel=1e-9)
    assert np.asarray(res.extra["knots"]).shape == (32, 5)


@pytest.mark.parametrize("options,field", [({"popsize": 2}, "popsize"),
                                           ({"sigma": 0.0}, "sigma"),
                                           ({"sigma": "wide"}, "sigma"),
                                           ({"knots": 1}, "knots"),
                                           ({"pop": 10}, "pop")])
def test_bad_options_are_named(world, options, field):
    with pytest.raises(ValueError, match=field):
        agplan.plan(experiment(1), world, planner="cmaes", iterations=2, progress=False,
                    options=options)


def test_batch_evaluation_agrees_and_ignores_the_threads(world):
    """evaluate_tracker_batch (the swarm's own evaluation, which cmaes ranks its samples
    by) gives the same F on one thread or two, agrees with evaluate_tracker_fast to float
    rounding, and refuses a matrix that is not whole knot sets."""
    from agplan.model.bridge import core_margins
    sc = resolve_headings(world, experiment(1))
    cw, csc, cm = core_world(world), core_scenario(sc), core_margins(agplan.Margins())
    cr, cfg = route_for(world, sc)[1], _core.TrackerConfig()
    lo, hi = (np.asarray(b) for b in _core.tracker_box(cfg, csc.limits, cm))
    rng = np.random.default_rng(7)
    base = centreline_knots(cfg, sc, agplan.Margins())
    # 37 sets: some that arrive, some that leave the road early (rollouts of every length).
    sets = np.vstack([np.clip(base + rng.normal(0, s, base.shape) * (hi - lo), lo, hi)
                      for s in np.linspace(0.0, 0.3, 37)])
    one = np.asarray(_core.evaluate_tracker_batch(cw, csc, cr, cfg, sets, cm, 1))
    two = np.asarray(_core.evaluate_tracker_batch(cw, csc, cr, cfg, sets, cm, 2))
    fast = np.asarray(_core.evaluate_tracker_fast(cw, csc, cr, cfg, sets, cm))
    assert one.shape == (37,)
    np.testing.assert_array_equal(one, two)
    np.testing.assert_allclose(one, fast, rtol=1e-3)
    assert one.max() > 10 * one.min()    # the spread: not 37 copies of one plan
    with pytest.raises(ValueError, match="knots"):
        _core.evaluate_tracker_batch(cw, csc, cr, cfg, np.zeros((cfg.knots + 1, 5)), cm)
    with pytest.raises(ValueError, match="threads"):
        _core.evaluate_tracker_batch(cw, csc, cr, cfg, base, cm, -1)
    # A NaN would pass the clip to the box and be evaluated as whatever the kernel made of
    # it: refused, by its place (set 1's row 3, channel 2).
    bad = np.vstack([base, base])
    bad[cfg.knots + 3, 2] = np.nan
    for evaluate in (_core.evaluate_tracker_batch, _core.evaluate_tracker_fast):
        with pytest.raises(ValueError, match=rf"knots\[{cfg.knots + 3}\]\[2\] must be finite"):
            evaluate(cw, csc, cr, cfg, bad, cm)


def test_a_warm_start_of_another_knot_count_is_refused(world):
    # A replan's warm start (PlanContext.initial) holds the swarm's 16 knots; cmaes plans
    # in 32: named, not a broadcast error.
    from agplan import planners
    from agplan.planners.registry import PlanContext
    sc = resolve_headings(world, experiment(1))
    ctx = PlanContext(world=world, scenario=sc, particles=2, iterations=2, seed=1,
                      init="guided", guided_fraction=0.15, threads=1, time_limit_s=None,
                      margins=agplan.Margins(), progress=False, initial=[np.zeros((16, 5))])
    with pytest.raises(ValueError, match=r"32 x 5, got 16 x 5"):
        planners.get("cmaes")(ctx)
