"""A planner added in this one file and nowhere else: random search over control sequences
(the best of `particles` uniform draws per iteration, by the core's float model). It is
registered for the length of this module and held to the contract every built-in planner
keeps (test_planner_contract.CONTRACT)."""
import time
from dataclasses import dataclass

import numpy as np
import pytest

import agplan
from agplan import _core, planners
from agplan.model import core_margins, core_scenario, core_world
from agplan.model.reference import control_box
from test_planner_contract import CONTRACT, HISTORY_END

NAME = "random_search"


@dataclass
class RandomSearchOptions:
    spread: float = 0.05      # draws are uniform in this fraction of the control box

    def validate(self) -> None:
        if not 0 < self.spread <= 1:
            raise ValueError(f"spread must be in (0, 1], got {self.spread!r}")


def random_search(ctx: planners.PlanContext) -> planners.RawPlan:
    t0 = time.perf_counter()
    opts = planners.apply_options(NAME, ctx.options, RandomSearchOptions(), ("spread",))
    sc = ctx.scenario
    box = opts.spread * control_box(sc.limits)
    rng = np.random.default_rng(ctx.seed)
    cw, csc, cm = core_world(ctx.world), core_scenario(sc), core_margins(ctx.margins)
    best, best_f, history, status, it = None, np.inf, [], "solved", 0
    for it in range(ctx.iterations + 1):   # the first draw is the initialisation
        if best is not None and time.perf_counter() - t0 > ctx.time_limit:
            status = "timeout"
            break
        draws = rng.uniform(-box, box, size=(ctx.particles, sc.N, 5))
        f = np.asarray(_core.evaluate_fast(cw, csc, draws.reshape(-1, 5), cm))
        j = int(np.argmin(f))
        if f[j] < best_f:
            best, best_f = draws[j], float(f[j])
        history.append(best_f)
    return planners.RawPlan(status=status, controls=best, history=np.asarray(history),
                            iterations=it, evaluations=len(history) * ctx.particles,
                            runtime_s=time.perf_counter() - t0,
                            settings={"spread": opts.spread})


@pytest.fixture(scope="module", autouse=True)
def registered():
    planners.register(NAME, random_search)
    HISTORY_END[NAME] = float_cost
    yield
    planners.unregister(NAME)
    del HISTORY_END[NAME]


def float_cost(res, world) -> float:
    """What this planner's history measures: the core's float F, with the run's margins, of
    the controls it returns."""
    margins = core_margins(agplan.Margins(**res.settings["margins"]))
    return float(_core.evaluate_fast(core_world(world), core_scenario(res.scenario),
                                     np.asarray(res.raw["controls"]), margins)[0])


def test_it_is_listed_and_plans(world):
    assert NAME in planners.names()
    res = agplan.plan(agplan.experiment(1), world, planner=NAME, seed=1, particles=4, iterations=2,
                      progress=False, options={"spread": 0.01}, smooth=False)
    assert res.planner == NAME and res.settings["spread"] == 0.01
    assert res.uav.shape == (agplan.experiment(1).N + 1, 7)


def test_its_options_go_through_the_one_scheme(world):
    for options, field in (({"spread": 2.0}, "spread"), ({"spread": "wide"}, "spread"),
                           ({"width": 1.0}, "width")):
        with pytest.raises(ValueError, match=f"{NAME}.*{field}"):
            agplan.plan(agplan.experiment(1), world, planner=NAME, seed=1, particles=4,
                        iterations=1, progress=False, options=options)


@pytest.mark.parametrize("check,world_fixture", CONTRACT, ids=[c.__name__[6:] for c, _ in CONTRACT])
def test_contract(request, check, world_fixture):
    check(NAME, request.getfixturevalue(world_fixture))
