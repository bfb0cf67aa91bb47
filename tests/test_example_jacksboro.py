"""examples/jacksboro.py plans a verified trajectory on matplotlib's real DEM (a small
budget here; the figures are the plotting tests' business)."""
import json
import sys
from pathlib import Path

import pytest

pytest.importorskip("pyproj")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import jacksboro  # noqa: E402


def test_jacksboro_plans_a_verified_trajectory(tmp_path):
    code = jacksboro.main(["--out", str(tmp_path), "--particles", "10", "--iterations", "3",
                           "--no-figures"])
    summary = json.loads((tmp_path / "jacksboro.json").read_text())
    assert code == 0 and summary["feasible"] and summary["verify_violations"] == 0
    assert summary["world"]["epsg"] == 32616 and summary["world"]["cell_size_m"] == 10.0
    # Real relief: the window spans hundreds of metres, the valley route is over a km.
    lo, hi = summary["world"]["elevation_m"]
    assert hi - lo > 300 and summary["route_length_m"] > 1000
    assert summary["goal_deviation_ugv_m"] < 1.0
