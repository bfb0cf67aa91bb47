"""The result folder's files (result.json, trajectory.csv) under the name they have always
had here: the format lives in agplan.io.results, beside the other file formats, so that
agplan.io (the exports) reads result folders without importing agplan.report."""
from ..io.results import (CONTROL_COLUMNS, RESULT_FILE, STATE_COLUMNS, TRAJECTORY_COLUMNS,
                          check_out_dir, load_result, load_world_for, result_dir, save_result,
                          scenario_from_dict, scenario_to_dict, update_runtime,
                          write_result_files)

__all__ = ["save_result", "load_result", "TRAJECTORY_COLUMNS", "scenario_to_dict",
           "scenario_from_dict", "load_world_for", "check_out_dir", "result_dir",
           "write_result_files", "update_runtime", "STATE_COLUMNS", "CONTROL_COLUMNS",
           "RESULT_FILE"]
