"""Planner "ipopt" on a fleet: the joint NLP of every vehicle, warm-started from the
coordinated default plan, judged by the fleet verifier; the 1 + 1 fleet keeps the pair's."""
from pathlib import Path

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

import agplan  # noqa: E402
from agplan.check.fleet_verify import verify_fleet  # noqa: E402
from agplan.fleet_plan import plan_fleet  # noqa: E402
from agplan.io.fleet_file import load_fleet  # noqa: E402
from agplan.model.fleet import Fleet, closest_approach  # noqa: E402
from agplan.planners import fleet_ipopt  # noqa: E402
from agplan.planners.guided import resolve_headings  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "fleet"
SMALL = dict(particles=40, iterations=20, progress=False)


@pytest.fixture(scope="module")
def relay(world):
    fleet = load_fleet(EXAMPLES / "relay.yaml")[0]
    return fleet, plan_fleet(fleet, world, seed=1, **SMALL)


def _transcription(world, fleet):
    judged = {p.uav: resolve_headings(world, p.scenario) for p in fleet.pairs()}
    return fleet_ipopt.FleetTranscription(world, fleet, judged)


def test_separation_rows_are_the_squared_distances_at_the_substeps(world, relay):
    fleet, warm = relay
    nlp = _transcription(world, fleet)
    w0 = nlp.pack(warm.states, warm.controls)
    g = np.asarray(ca.Function("g", [nlp.w_sym], [nlp.g_sym])(w0)).ravel()
    parts = sum(t.g_sym.shape[0] for t in nlp.parts)
    N, M = fleet.N, fleet_ipopt.SEPARATION_SUBSTEPS
    # relay: one shared UGV (its coupling rows are 0 at a plan that shares it), then the
    # one UAV pair eye/relay, then the link eye-relay.
    coupling = 5 * N + 2 * N
    assert np.all(g[parts:parts + coupling] == 0.0)
    sep = g[parts + coupling:parts + coupling + N * M]
    assert nlp.separation_rows == N * M
    A, B = warm.states["eye"][:, :3], warm.states["relay"][:, :3]
    assert np.allclose(sep[:N], np.sum((A[1:] - B[1:]) ** 2, axis=1))
    s = 1.0 / M
    mid = (1 - s) * (A[:-1] - B[:-1]) + s * (A[1:] - B[1:])
    assert np.allclose(sep[N:2 * N], np.sum(mid ** 2, axis=1))
    # No sample is below the closest approach, and the closest approach not below the
    # least sample by more than the margin the module's docstring derives.
    d, _ = closest_approach(A, B)
    assert np.sqrt(sep.min()) >= d.min() - 1e-9
    lo = nlp.lbg[parts + coupling:parts + coupling + N * M]
    assert np.all(lo == (fleet.separation.uav_m + fleet_ipopt.SEPARATION_MARGIN_M) ** 2)


def test_a_shared_ugvs_terms_count_once(world, relay):
    fleet, warm = relay
    nlp = _transcription(world, fleet)
    w0 = nlp.pack(warm.states, warm.controls)
    f = float(ca.Function("f", [nlp.w_sym], [nlp.f_sym])(w0))
    first, second = [t.terms(wi) for t, wi in zip(nlp.parts, nlp.split(w0))]
    b = fleet.weights.as_tuple()
    keys = ("F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D")
    want = sum(bi * first[k] for bi, k in zip(b, keys)) + sum(
        bi * second[k] for bi, k in zip(b[:3], keys[:3]))
    assert f == pytest.approx(nlp.scale * want, rel=1e-12)


def test_joint_nlp_on_a_head_on_fleet_is_verified_and_no_worse(world):
    fleet = load_fleet(EXAMPLES / "head_on.yaml")[0]
    res = plan_fleet(fleet, world, planner="ipopt", seed=1, options={"max_iter": 12}, **SMALL)
    nlp = res.settings["joint_nlp"]
    assert res.planner == "ipopt" and nlp["iterations"] <= 12
    assert res.feasible == (verify_fleet(world, fleet, res.states) == [])
    assert res.objective["F"] == pytest.approx(nlp["F"], rel=1e-9)
    if nlp["returned"] != "warm start":
        assert res.feasible and nlp["F"] < nlp["F_warm"]
        assert res.fleet_metrics["min_ugv_separation_m"] >= fleet.separation.ugv_m
        # The returned controls are the core's: each pair re-simulates to its states.
        from agplan.model import bridge
        for p in fleet.pairs():
            U = np.hstack([res.controls[p.uav], res.controls[p.ugv]])
            uav, ugv, _, _ = bridge.exact_rollout(world, resolve_headings(world, p.scenario), U)
            assert np.array_equal(uav, res.states[p.uav]) and np.array_equal(ugv, res.states[p.ugv])


def test_one_plus_one_ipopt_is_the_pairs_planner(world):
    sc = agplan.experiment(1)
    kw = dict(seed=3, options={"max_iter": 3}, progress=False)
    want = agplan.plan(sc, world, "ipopt", **kw)
    got = plan_fleet(Fleet.from_scenario(sc), world, "ipopt", **kw)
    assert "joint_nlp" not in got.settings
    assert got.objective["F"] == want.objective["F"]
    assert np.array_equal(got.states["uav"], want.uav)


def test_bad_nlp_option_names_it(world):
    fleet = load_fleet(EXAMPLES / "head_on.yaml")[0]
    with pytest.raises(ValueError, match="max_itr"):
        plan_fleet(fleet, world, planner="ipopt", seed=1, options={"max_itr": 3}, **SMALL)
