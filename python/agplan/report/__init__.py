"""What a run leaves behind: the figures drawn from result.json and trajectory.csv. Those
two files are a format other tools read (agplan.io.results); their readers and writers are
named here too. The figures need matplotlib; import agplan.report.plots for them; view()
writes the interactive page (page.py)."""
from ..io.results import (TRAJECTORY_COLUMNS, load_result, load_world_for, save_result,
                          scenario_from_dict, scenario_to_dict)
from .page import view

__all__ = ["TRAJECTORY_COLUMNS", "save_result", "load_result", "load_world_for",
           "scenario_to_dict", "scenario_from_dict", "view"]
