"""The fleet result files under the report's name: the format lives in
agplan.io.fleet_results, beside result.json's (agplan.io.results)."""
from ..io.fleet_results import (VEHICLE_COLUMNS, VEHICLES_DIR, fleet_from_dict, fleet_to_dict,
                                is_fleet_result, load_fleet_result, pair_vehicle_entries,
                                read_vehicle_csv, save_fleet_result, write_fleet_files,
                                write_vehicle_csv)

__all__ = ["VEHICLE_COLUMNS", "write_vehicle_csv", "read_vehicle_csv", "write_fleet_files",
           "save_fleet_result", "pair_vehicle_entries", "fleet_to_dict", "fleet_from_dict",
           "load_fleet_result", "is_fleet_result", "VEHICLES_DIR"]
