"""The same seed gives the same plan in two separate processes (a fresh interpreter each:
no state shared through the core, OMPL's generators or Python's hash seed)."""
import json
import os
import subprocess
import sys

import pytest

import agplan

CASES = {
    "apso": ["--experiment", "2", "--particles", "20", "--iterations", "8"],
    # Enough samples for the tree to reach the goal on Experiment 1 with seed 3.
    "rrtstar": ["--experiment", "1", "--option", "iterations=8000"],
}


def plan_in_a_new_process(out, planner, extra):
    cmd = [sys.executable, "-c", "import sys; from agplan.cli import main; sys.exit(main())",
           "plan", "--planner", planner, "--seed", "3", "--out", str(out),
           "--quiet", "--no-plots", *extra]
    # A different hash seed per process: nothing may depend on set or dict-of-str order.
    env = dict(os.environ, PYTHONHASHSEED=str(len(str(out))))
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode in (0, 3), done.stdout + done.stderr   # 3: infeasible, still a plan
    assert json.loads((out / "result.json").read_text())["status"] == "solved"
    return (out / "trajectory.csv").read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("planner", sorted(CASES))
def test_same_seed_same_trajectory_in_two_processes(tmp_path, planner):
    if planner == "rrtstar" and not hasattr(agplan._core, "RrtStarPlanner"):
        pytest.skip("built without OMPL")
    a = plan_in_a_new_process(tmp_path / "a", planner, CASES[planner])
    b = plan_in_a_new_process(tmp_path / "b-second", planner, CASES[planner])
    assert len(a) > 1000          # a plan, not an empty file
    assert a == b
