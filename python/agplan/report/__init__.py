"""What a run leaves behind: result.json and trajectory.csv (a contract other tools read)
and the figures drawn from them. The figures need matplotlib; import agplan.report.plots
for them; view() writes the interactive page (page.py)."""
from .page import view
from .results import (TRAJECTORY_COLUMNS, load_result, load_world_for, save_result,
                      scenario_from_dict, scenario_to_dict)

__all__ = ["TRAJECTORY_COLUMNS", "save_result", "load_result", "load_world_for",
           "scenario_to_dict", "scenario_from_dict", "view"]
