"""A returned plan starts exactly in the scenario's start state, headings included, and its
controls integrated from that start reproduce its states; the status is agplan.Status."""
import json

import numpy as np
import pytest

import agplan
from agplan import _core, planners
from agplan.report.results import load_result


@pytest.fixture(scope="module", params=["controls", "tracker"])
def smoothed(world, request):
    # The per-step encoding's plan (PCHIP, which takes it on the first tries) and the
    # tracker's (the path smoothing, whose UAV may turn at rest as the raw plan's does).
    res = agplan.plan(agplan.experiment(1), world, particles=40, iterations=30, seed=2,
                      progress=False, options={"encoding": request.param})
    assert res.smoothing["returned"] == "smoothed"
    assert res.smoothing["method"] == {"controls": "pchip", "tracker": "path"}[request.param]
    return res


def test_smoothed_plan_starts_in_the_start_state(smoothed):
    sc = smoothed.scenario
    assert smoothed.uav[0, 6] == sc.heading_uav and smoothed.ugv[0, 3] == sc.heading_ugv
    assert tuple(smoothed.uav[0, :3]) == tuple(sc.start_uav)
    assert tuple(smoothed.ugv[0, :2]) == tuple(sc.start_ugv)
    assert (smoothed.uav[0, 3], smoothed.uav[0, 5], smoothed.ugv[0, 2], smoothed.ugv[0, 4]) == (
        sc.speed_uav, sc.pitch_uav, sc.speed_ugv, sc.steer_ugv)


def test_controls_reproduce_the_states(world, smoothed, tmp_path):
    # Through the files too: what trajectory.csv holds is what the controls drive.
    smoothed.save(tmp_path / "r")
    table = np.loadtxt(tmp_path / "r" / "trajectory.csv", delimiter=",", skiprows=1)
    _, uav, ugv = load_result(tmp_path / "r")
    roll = _core.simulate(planners.core_world(world), planners.core_scenario(smoothed.scenario),
                          np.ascontiguousarray(table[:-1, 13:18]), _core.Margins.zero())
    assert np.abs(np.asarray(roll["uav"])[:, :3] - uav[:, :3]).max() < 1e-6
    assert np.abs(np.asarray(roll["ugv"])[:, :2] - ugv[:, :2]).max() < 1e-6


@pytest.mark.parametrize("column, code", [("uav", 6), ("ugv", 3)])
def test_verifier_checks_the_start_headings(world, smoothed, column, code):
    uav, ugv = smoothed.uav.copy(), smoothed.ugv.copy()
    (uav if column == "uav" else ugv)[0, code] += 3e-4
    found = agplan.verify(world, smoothed.scenario, uav, ugv)
    assert any(v.constraint == "start_state" and "heading" in v.message for v in found)
    # A whole turn off is the same heading.
    uav, ugv = smoothed.uav.copy(), smoothed.ugv.copy()
    (uav if column == "uav" else ugv)[0, code] += 2 * np.pi
    assert not any(v.constraint == "start_state"
                   for v in agplan.verify(world, smoothed.scenario, uav, ugv))


def test_status_is_the_cores_enum_as_words(smoothed, tmp_path):
    assert [s.value for s in agplan.Status] == list(_core.Status.__members__)
    assert [s.core.value for s in agplan.Status] == list(range(len(agplan.Status)))
    assert smoothed.status is agplan.Status.solved and smoothed.status == "solved"
    assert f"{smoothed.status}" == "solved" and str(smoothed.status) == "solved"
    assert [s.has_plan for s in agplan.Status] == [_core.has_plan(s.core) for s in agplan.Status]
    assert agplan.Status.of(_core.Status.timeout) is agplan.Status.timeout
    for bad in ("done", 3, None):
        with pytest.raises(ValueError, match="status must be one of") as e:
            agplan.Status.of(bad)
        assert f"got {bad!r}" in str(e.value) and "solved, timeout" in str(e.value)
    smoothed.save(tmp_path / "s")
    assert json.loads((tmp_path / "s" / "result.json").read_text())["status"] == "solved"
