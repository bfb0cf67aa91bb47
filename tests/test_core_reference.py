"""The C++ core against the independent NumPy reference (agplan.model.reference)."""
import numpy as np
import pytest

from agplan import _core
from agplan.check.verify import excess
from agplan.model import reference
from agplan.model.bridge import core_margins, core_scenario, core_world
from agplan.scenario import Margins, experiment

TERMS = ["F", "F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D", "punish_uav", "punish_ugv",
         "punish_constraints"]


def _random_controls(rng, sc, n, scale=1.0):
    box = reference.control_box(sc.limits)
    return rng.uniform(-1, 1, size=(n, sc.N, 5)) * box * scale


@pytest.mark.parametrize("margins", [Margins.zero(), Margins()], ids=["no-margins", "margins"])
@pytest.mark.parametrize("exp", [1, 2, 3, 4])
def test_exact_path_matches_reference(world, rng, exp, margins):
    sc = experiment(exp).with_(heading_uav=1.1, heading_ugv=0.7)
    U = _random_controls(rng, sc, 12, scale=0.4)
    U[0] *= 5.0  # commands outside the box are clipped by both
    ref = reference.objective(world, sc, U, margins=margins)
    judged = reference.objective(world, sc, U, margins=margins, penalty=excess)
    rollout = reference.simulate(world, sc, U)
    for j in range(U.shape[0]):
        out = _core.simulate(core_world(world), core_scenario(sc), U[j], core_margins(margins))
        np.testing.assert_allclose(out["uav"], rollout.uav[j], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out["ugv"], rollout.ugv[j], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out["controls"], rollout.controls[j], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(out["roll_rate"], rollout.roll_rate[j], rtol=1e-9, atol=1e-12)
        for k in TERMS:
            np.testing.assert_allclose(out["optimiser_terms"][k], ref[k][j], rtol=1e-9, atol=1e-9,
                                       err_msg=k)
            np.testing.assert_allclose(out["terms"][k], judged[k][j], rtol=1e-9, atol=1e-9,
                                       err_msg=k)


def test_lateral_limits_off_matches_reference(world, rng):
    import dataclasses, math
    sc = experiment(1).with_(heading_ugv=1.2, heading_uav=1.2)
    sc = sc.with_(limits=dataclasses.replace(sc.limits, ugv_lat_acc_max=math.inf, uav_bank_max=math.inf))
    U = _random_controls(rng, sc, 4)
    ref = reference.objective(world, sc, U, lateral_limits=False)
    judged = reference.objective(world, sc, U, lateral_limits=False, penalty=excess)
    for j in range(4):
        out = _core.simulate(core_world(world), core_scenario(sc), U[j])
        assert out["optimiser_terms"]["punish_constraints"] == pytest.approx(
            ref["punish_constraints"][j], rel=1e-9, abs=1e-6)
        assert out["terms"]["punish_constraints"] == pytest.approx(
            judged["punish_constraints"][j], rel=1e-9, abs=1e-6)
        assert out["excess"]["uav_bank"] == out["excess"]["ugv_lateral_acceleration"] == 0.0


def test_float_kernel_tracks_exact_path(world, rng):
    sc = experiment(1).with_(heading_uav=1.2, heading_ugv=1.2)
    U = _random_controls(rng, sc, 100, scale=0.2)
    fast = np.asarray(_core.evaluate_fast(core_world(world), core_scenario(sc),
                                          U.reshape(-1, 5), core_margins(Margins())))
    exact = reference.objective(world, sc, U, margins=Margins())["F"]
    np.testing.assert_allclose(fast, exact, rtol=2e-3)
    double = [_core.simulate(core_world(world), core_scenario(sc), u,
                             core_margins(Margins()))["optimiser_terms"]["F"] for u in U[:10]]
    np.testing.assert_allclose(fast[:10], double, rtol=2e-3)


def test_distance_fields_match_scipy(world):
    cw = core_world(world)
    np.testing.assert_allclose(cw.edt, world.edt_grid, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cw.sdf, world.sdf_grid, rtol=0, atol=1e-9)
    for x, y in [(515.0, 75.0), (700.3, 600.7), (10.0, 1190.0)]:
        assert cw.height(x, y) == pytest.approx(float(world.height(x, y)), abs=1e-9)
        assert cw.clearance(x, y) == pytest.approx(float(world.clearance(x, y)), abs=1e-9)


def test_nonzero_initial_state_matches_reference(world, rng):
    # APSO's segments start where the previous one ended: moving, pitched, steering.
    sc = experiment(1).with_(heading_uav=1.1, heading_ugv=1.0, speed_uav=12.5, pitch_uav=-0.2,
                             speed_ugv=9.0, steer_ugv=0.3, N=120)
    U = _random_controls(rng, sc, 3, scale=0.5)
    rollout = reference.simulate(world, sc, U)
    ref = reference.objective(world, sc, U, margins=Margins())
    judged = reference.objective(world, sc, U, margins=Margins(), penalty=excess)
    assert np.all(rollout.uav[:, 0, 3] == 12.5) and np.all(rollout.ugv[:, 0, 4] == 0.3)
    for j in range(U.shape[0]):
        out = _core.simulate(core_world(world), core_scenario(sc), U[j], core_margins(Margins()))
        np.testing.assert_allclose(out["uav"], rollout.uav[j], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out["ugv"], rollout.ugv[j], rtol=1e-9, atol=1e-9)
        for k in TERMS:
            np.testing.assert_allclose(out["optimiser_terms"][k], ref[k][j], rtol=1e-9, atol=1e-9,
                                       err_msg=k)
            np.testing.assert_allclose(out["terms"][k], judged[k][j], rtol=1e-9, atol=1e-9,
                                       err_msg=k)
