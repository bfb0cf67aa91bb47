"""The numbers the paper reports in its Section 5 (Huang, Qi & Zheng 2026), as printed."""
from __future__ import annotations

TERMS5 = ("F_UGV_E", "F_UGV_D", "F_UAV_H", "F_UAV_E", "F_UAV_D")

# Sec. 5.2 and Table 6: F and the five sub-objectives per experiment (Experiment 1 from
# the text of Sec. 5.2).
TABLE6 = {
    1: {"F": 119117.8, "F_UGV_E": 2866.7, "F_UGV_D": 50988.3, "F_UAV_H": 3146.0,
        "F_UAV_E": 9711.3, "F_UAV_D": 85499.2},
    2: {"F": 129388.2, "F_UGV_E": 2989.1, "F_UGV_D": 55691.5, "F_UAV_H": 2689.9,
        "F_UAV_E": 11343.4, "F_UAV_D": 56661.2},
    3: {"F": 172614.7, "F_UGV_E": 1694.0, "F_UGV_D": 77500.8, "F_UAV_H": 2502.9,
        "F_UAV_E": 5753.2, "F_UAV_D": 82495.2},
    4: {"F": 74174.8, "F_UGV_E": 4266.1, "F_UGV_D": 25579.8, "F_UAV_H": 3683.3,
        "F_UAV_E": 14202.6, "F_UAV_D": 26444.4},
}

# Table 4: the five sub-objectives of Experiment 1 per weight group of Table 3.
TABLE4 = {
    1: (1178.4, 81995.9, 1067.3, 2416.8, 83592.1),
    2: (1959.1, 92448.4, 1830.9, 9712.4, 94426.1),
    3: (2287.5, 65538.3, 3427.5, 7261.5, 64007.9),
    4: (2866.7, 50988.3, 3146.0, 9711.3, 85499.2),
    5: (2870.2, 65430.3, 2934.3, 7104.5, 66199.4),
    6: (4875.5, 51288.9, 7818.67, 14336.9, 51504.4),
    7: (4250.1, 39513.7, 4073.1, 15770.9, 41160.8),
}

# Sec. 5.2: the variation factor (max / min over the seven groups) of each term.
SENSITIVITY_FACTORS = {"F_UGV_D": 2.34, "F_UAV_D": 2.29, "F_UAV_H": 7.33, "F_UAV_E": 6.52,
                       "F_UGV_E": 4.14}

RUNTIME_EXP1_S = 275.08   # MATLAB R2024a

# Sec. 5.3: standard PSO on Experiment 1.
EXP5 = {"F": 124701.4, "F_UGV_E": 3624.5, "F_UAV_E": 13346.2}
# Sec. 5.4, Eq. (24): cumulative heading changes (rad) without and with PCHIP.
EXP6 = {"raw": {"heading_change_ugv_rad": 143.7114, "heading_change_uav_rad": 178.1869},
        "smoothed": {"heading_change_ugv_rad": 53.3178, "heading_change_uav_rad": 43.8707}}
# Sec. 5.5: APSO on Experiment 1.
EXP7 = {"goal_deviation_ugv_m": 19.38, "goal_deviation_uav_m": 10.61, "F_UGV_D": 80533.27,
        "F_UAV_D": 78862.71, "F_UGV_E": 4988.29, "F_UAV_E": 15662.25,
        "heading_change_ugv_rad": 39.3228, "heading_change_uav_rad": 109.7808}
# Sec. 5.5 compares APSO's F_UAV.D with 52,363.7 for AIWPSO (not Sec. 5.2's 85,499.2).
EXP7_AIWPSO_F_UAV_D = 52363.7
# Sec. 5.5: RRT* on Experiment 1.
RRTSTAR = {"F_UGV_D": 81103.04, "F_UAV_H": 6934.9, "F_UAV_D": 80097.94}
