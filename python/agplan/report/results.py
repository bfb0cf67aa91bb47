"""The result folder's files (result.json, trajectory.csv) under the name they have always
had here: the format lives in agplan.io.results, beside the other file formats, so that
agplan.io (the exports) reads result folders without importing agplan.report. The
published JSON Schema of result.json (result.schema.json) lives beside this module."""
import json
from pathlib import Path

from ..io.results import (CONTROL_COLUMNS, RESULT_FILE, RESULT_FILES, STATE_COLUMNS,
                          TRAJECTORY_COLUMNS, check_out_dir, figure_folder, is_result_file,
                          kept_entries, folder_id, load_result, load_world_for, result_dir, save_result,
                          scenario_from_dict, scenario_to_dict, update_runtime,
                          write_result_files)

__all__ = ["save_result", "load_result", "TRAJECTORY_COLUMNS", "scenario_to_dict",
           "scenario_from_dict", "load_world_for", "check_out_dir", "result_dir",
           "write_result_files", "update_runtime", "folder_id", "figure_folder", "STATE_COLUMNS", "CONTROL_COLUMNS",
           "RESULT_FILE", "RESULT_FILES", "is_result_file", "kept_entries", "result_schema",
           "SCHEMA_FILE"]

SCHEMA_FILE = Path(__file__).with_name("result.schema.json")


def result_schema() -> dict:
    """The JSON Schema (draft 2020-12) of result.json, a pair's run and a fleet's; its
    `x-trajectory-csv` lists the columns of trajectory.csv. Every key result.json may hold
    is in it, described."""
    return json.loads(SCHEMA_FILE.read_text())
