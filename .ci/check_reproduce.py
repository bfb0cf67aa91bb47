#!/usr/bin/env python3
"""CI: a `agplan reproduce --quick` report must hold every table and figure of the paper's
Section 5 that the full report holds, each one non-empty."""
import csv
import re
import sys
from pathlib import Path

TABLES = ("summary", "planners", "table4", "table6", "exp5", "exp6", "exp7", "rrtstar",
          "sensitivity_factors", "pareto")
FIGURES = ("fig5_8_exp1_topview", "fig5_8_exp1_terrain3d", "fig5_8_exp1_speed",
           "fig5_8_exp1_acceleration", "fig5_8_exp1_distance", "fig9_pareto",
           "fig10_exp2_topview", "fig10_exp3_topview", "fig10_exp4_topview",
           "fig11_pso_topview", "fig12_13_pchip_topview", "fig14_apso_topview",
           "fig15_rrtstar_topview", "sec52_table4_sensitivity", "sec52_table6_ratios",
           "sec53_convergence", "sec55_baselines")


def main(out: Path) -> int:
    report = (out / "report.md").read_text()
    missing = []
    for t in TABLES:
        p = out / f"{t}.csv"
        if not p.is_file() or len(list(csv.reader(p.open()))) < 2 or f"({t}.csv)" not in report:
            missing.append(f"table {t}")
    if not (out / "runs.csv").is_file():
        missing.append("runs.csv (every run)")
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    for f in FIGURES:
        hits = [x for x in linked if f"/{f}.png" in x or x.endswith(f"{f}.png")]
        if not hits or (out / hits[0]).read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
            missing.append(f"figure {f}")
    if missing:
        print("report is missing: " + ", ".join(missing))
        return 1
    print(f"report complete: {len(TABLES)} tables, {len(FIGURES)} figures")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
