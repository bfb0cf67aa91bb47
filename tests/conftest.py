import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# Property and fuzz tests draw the same cases on every run (derandomised: CI and a
# developer see the same examples); AGPLAN_FUZZ_SCALE multiplies their case counts for a
# longer hunt, e.g. AGPLAN_FUZZ_SCALE=20 pytest tests/test_fuzz.py.
settings.register_profile("agplan", derandomize=True, deadline=None, database=None,
                          print_blob=True, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
settings.load_profile("agplan")
FUZZ_SCALE = float(os.environ.get("AGPLAN_FUZZ_SCALE", "1"))


def pytest_terminal_summary(terminalreporter):
    """The count of fuzz cases tried per reader (tests/fuzzing.py), whatever -s says."""
    from fuzzing import COUNTS
    if not COUNTS:
        return
    tr = terminalreporter
    tr.section(f"fuzz cases (AGPLAN_FUZZ_SCALE={FUZZ_SCALE:g})")
    for name in sorted(COUNTS):
        c = COUNTS[name]
        tr.write_line(f"{name:<24} {sum(c.values()):6d} cases: "
                      + ", ".join(f"{c[k]} {k}" for k in sorted(c)))
    tr.write_line(f"{'total':<24} {sum(sum(c.values()) for c in COUNTS.values()):6d} cases")


def examples(n: int) -> int:
    """A test's case count, scaled by AGPLAN_FUZZ_SCALE."""
    return max(1, int(round(n * FUZZ_SCALE)))


def validate_result_file(path) -> None:
    """Fail unless `path` (a result.json) holds what agplan's published schema allows."""
    import json

    import jsonschema
    from agplan.report.results import result_schema
    validator = jsonschema.Draft202012Validator(result_schema())
    with open(path) as fh:
        doc = json.load(fh)
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.path))
    assert not errors, f"{path} breaks result.schema.json: " + "; ".join(
        f"{'/'.join(map(str, e.path)) or '(top)'}: {e.message[:200]}" for e in errors[:5])


@pytest.fixture(scope="session", autouse=True)
def results_match_the_schema():
    """Every result a test plans and writes in this process, a pair's or a fleet's, is
    validated against result.schema.json as it is written (the signal tests validate their
    children's). Stand-ins a test builds by hand to draw from (not a PlanResult or a
    FleetResult) are not results."""
    from agplan.api import PlanResult
    from agplan.fleet_plan import FleetResult
    from agplan.io import fleet_results, results
    from agplan.report import fleet_results as report_fleet_results
    from agplan.report import results as report_results

    def validating(write, kind):
        def write_and_validate(res, out):
            write(res, out)
            if isinstance(res, kind):
                validate_result_file(os.path.join(out, results.RESULT_FILE))
        return write_and_validate
    pair = validating(results.write_result_files, PlanResult)
    fleet = validating(fleet_results.write_fleet_files, FleetResult)
    with pytest.MonkeyPatch.context() as mp:
        # The writers where they are defined and where they are imported from by name.
        for module in (results, report_results):
            mp.setattr(module, "write_result_files", pair)
        for module in (fleet_results, report_fleet_results):
            mp.setattr(module, "write_fleet_files", fleet)
        yield


@pytest.fixture(scope="session")
def world():
    from agplan.world.worldgen import paper_world
    return paper_world()


@pytest.fixture
def no_planning(monkeypatch):
    """Fail the test if the CLI gets as far as planning."""
    import agplan.api

    def refuse(*a, **k):
        raise AssertionError("plan() was called; the request should have been refused first")
    monkeypatch.setattr(agplan.api, "plan", refuse)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def cut_world():
    """A straight 24 m road along x in a valley, cut by 20 m of rock halfway: the UGV
    cannot reach the goal, the UAV could fly over."""
    from agplan.world import World
    rows, cols = 40, 150
    y = np.arange(rows)[:, None] * 2.0
    x = np.arange(cols)[None, :] * 2.0
    off = np.abs(y - 40.0)
    road = (off <= 12.0) & np.ones_like(x, dtype=bool)
    gap = (x >= 140.0) & (x <= 160.0)
    elev = np.where(road, 0.0, 0.02 * (off - 12.0) ** 2)
    elev = np.where(road & gap, 3.0, elev) * np.ones_like(x)
    return World(elev, road & ~gap, 2.0, (0.0, 0.0), [])
