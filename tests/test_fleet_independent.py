"""Fleets not in the repository, of the three kinds of issue 18 (two pairs head-on, a
convoy of three pairs, one UGV with two UAVs of which one relays for the other), planned
at default settings through the command line: the project's verdict, and every constraint
recomputed from vehicles/*.csv and the world file alone by tests/fleet_oracle.py, which
uses none of agplan's code."""
import json
import subprocess
import sys

import pytest

import fleet_oracle

pytestmark = pytest.mark.slow


def _snap(world, xy):
    from agplan.model.validation import nearest_road_point
    from agplan.scenario import Limits
    x, y, _ = nearest_road_point(world, xy, Limits())
    return [round(float(x), 3), round(float(y), 3)]


def _fleets(world):
    s2, g2 = _snap(world, (742, 60)), _snap(world, (803, 1079))
    # A convoy on Experiment 4's road: starts and goals 25-30 m apart along it.
    conv_s = [_snap(world, p) for p in ((457, 63), (430, 63), (403, 63))]
    conv_g = [_snap(world, p) for p in ((630, 946), (622, 921), (614, 896))]
    convoy = []
    for k, (s, g) in enumerate(zip(conv_s, conv_g)):
        convoy += [{"name": f"c{k}", "kind": "ugv", "start": s, "goal": g},
                   {"name": f"c{k}_eye", "kind": "uav", "escorts": f"c{k}",
                    "start": s + [15 + 5 * k], "goal": g + [15 + 5 * k]}]
    s4, g4 = _snap(world, (457, 63)), _snap(world, (630, 946))
    return {
        "head_on_exp2": {"vehicles": [
            {"name": "up", "kind": "ugv", "start": s2, "goal": g2},
            {"name": "up_eye", "kind": "uav", "escorts": "up", "start": s2 + [15], "goal": g2 + [15]},
            {"name": "down", "kind": "ugv", "start": g2, "goal": s2},
            {"name": "down_eye", "kind": "uav", "escorts": "down", "start": g2 + [30], "goal": s2 + [30]}]},
        "convoy_exp4": {"vehicles": convoy},
        "relay_exp4": {"vehicles": [
            {"name": "truck", "kind": "ugv", "start": s4, "goal": g4},
            {"name": "eye", "kind": "uav", "escorts": "truck", "start": s4 + [14], "goal": g4 + [14]},
            {"name": "relay", "kind": "uav", "escorts": "truck", "start": s4 + [30], "goal": g4 + [30]}],
            "links": [["eye", "relay"]]},
    }


@pytest.mark.parametrize("kind", ["head_on_exp2", "convoy_exp4", "relay_exp4"])
def test_held_out_fleet_plans_feasibly_and_an_independent_check_agrees(kind, tmp_path):
    import yaml
    import agplan
    world = agplan.paper_world()
    doc = dict(name=kind, world={"builtin": "paper"}, seed=3,
               separation={"uav_m": 10, "ugv_m": 10}, **_fleets(world)[kind])
    (tmp_path / "f.yaml").write_text(yaml.safe_dump(doc))
    world_npz = tmp_path / "paper.npz"
    world.save(world_npz)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "agplan.cli", "plan", "--scenario",
                           str(tmp_path / "f.yaml"), "--out", str(out), "--quiet", "--no-plots"],
                          capture_output=True, text=True)
    result = json.loads((out / "result.json").read_text())
    assert proc.returncode == 0, (proc.stderr[-2000:], result.get("violations"))
    assert result["feasible"] is True
    broken = fleet_oracle.check(out, world_npz)
    assert broken == [], broken
