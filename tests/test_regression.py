"""Numbers that must not drift: F, the verifier's verdict, the status and both arrival times
of Experiments 1-4 at fixed seeds, against tests/data/regression_experiments.json.

Two tiers: `quick` (60 particles x 40 iterations, about a second a run, in every test run)
and `paper` (the default settings, 600 x 1000, several seconds a run: marked slow). The
results do not depend on the thread count, so any machine and any restructuring of the
core's threads must reproduce them.

A change that moves them on purpose (the model, a planner, the smoothing) updates the file
deliberately, and its commit says why:

    AGPLAN_UPDATE_REGRESSION=1 pytest tests/test_regression.py
"""
import json
import math
import os
from pathlib import Path

import pytest

import agplan

DATA = Path(__file__).parent / "data" / "regression_experiments.json"
UPDATE = os.environ.get("AGPLAN_UPDATE_REGRESSION") == "1"
SEED = 1
TIERS = {"quick": {"particles": 60, "iterations": 40}, "paper": {}}
# F is compared to 1e-9 relative: bit-identical on one build; the margin is for another
# compiler's last bits, far below what any change to the search moves.
F_REL = 1e-9
HOW_TO_UPDATE = ("If the change is deliberate, run `AGPLAN_UPDATE_REGRESSION=1 pytest "
                 "tests/test_regression.py` and commit tests/data/regression_experiments.json "
                 "with the reason in the commit message.")


def _numbers(res) -> dict:
    return {"status": str(res.status), "feasible": bool(res.feasible),
            "F": float(res.objective["F"]),
            "arrival_time_uav_s": float(res.metrics["arrival_time_uav_s"]),
            "arrival_time_ugv_s": float(res.metrics["arrival_time_ugv_s"])}


def _stored() -> dict:
    return json.loads(DATA.read_text()) if DATA.exists() else {}


def _write(tier: str, n: int, got: dict) -> None:
    doc = _stored()
    doc["about"] = ("F, the verdict, the status and the arrival times of Experiments 1-4 at a "
                    "fixed seed, checked by tests/test_regression.py. " + HOW_TO_UPDATE)
    entry = doc.setdefault("tiers", {}).setdefault(tier, {"settings": TIERS[tier], "seed": SEED,
                                                          "runs": {}})
    entry["runs"][str(n)] = got
    entry["runs"] = dict(sorted(entry["runs"].items()))
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n")


def _drift(want: dict, got: dict) -> list:
    out = []
    for key in ("status", "feasible"):
        if want[key] != got[key]:
            out.append(f"{key} {want[key]!r} is now {got[key]!r}")
    if not math.isclose(want["F"], got["F"], rel_tol=F_REL, abs_tol=0.0):
        out.append(f"F {want['F']!r} is now {got['F']!r} "
                   f"({(got['F'] - want['F']) / want['F']:+.3g} relative)")
    for key in ("arrival_time_uav_s", "arrival_time_ugv_s"):
        if not math.isclose(want[key], got[key], rel_tol=0.0, abs_tol=1e-9):
            out.append(f"{key} {want[key]!r} is now {got[key]!r}")
    return out


CASES = [pytest.param(tier, n, id=f"{tier}-exp{n}",
                      marks=[pytest.mark.slow] if tier == "paper" else [])
         for tier in TIERS for n in (1, 2, 3, 4)]


@pytest.mark.parametrize("tier, n", CASES)
def test_experiment_numbers_do_not_drift(tier, n, world):
    res = agplan.plan(agplan.experiment(n), world, seed=SEED, progress=False, **TIERS[tier])
    got = _numbers(res)
    if UPDATE:
        _write(tier, n, got)
        pytest.skip(f"wrote {tier} Experiment {n} into {DATA.name}")
    runs = _stored().get("tiers", {}).get(tier, {})
    assert runs.get("settings") == TIERS[tier] and runs.get("seed") == SEED, (
        f"{DATA.name} holds other settings for the {tier} tier. {HOW_TO_UPDATE}")
    want = runs.get("runs", {}).get(str(n))
    assert want is not None, f"{DATA.name} has no {tier} Experiment {n}. {HOW_TO_UPDATE}"
    drift = _drift(want, got)
    assert not drift, (f"Experiment {n} ({tier} tier, seed {SEED}) drifted: "
                       + "; ".join(drift) + ". " + HOW_TO_UPDATE)


def test_drift_is_reported_by_name():
    want = {"status": "solved", "feasible": True, "F": 100.0, "arrival_time_uav_s": 30.0,
            "arrival_time_ugv_s": 31.0}
    assert _drift(want, dict(want)) == []
    assert _drift(want, dict(want, F=100.0 * (1 + 1e-12))) == []
    got = dict(want, F=100.5, feasible=False, arrival_time_ugv_s=31.2)
    assert [d.split(" ")[0] for d in _drift(want, got)] == ["feasible", "F", "arrival_time_ugv_s"]
