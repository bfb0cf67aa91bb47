// Plain input structs of a planning problem: limits, weights, margins, scenario.
// Defaults are Table 1 of the paper plus the limits it leaves out (docs/model.md §4);
// Python reads them from here.
#pragma once

#include "agplan/types.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <string>

namespace agplan {

struct Limits {
  double uav_v_max = 45.0, ugv_v_max = 45.0;      // m/s
  double uav_a_max = 20.0, ugv_a_max = 10.0;      // m/s^2, symmetric
  double h_min_m = 10.0, h_max_m = 35.0;          // UAV band over the ground under the UGV
  double uav_clearance_m = 2.0;                   // vertical, z - H(x, y)
  double ugv_clearance_m = 5.0;                   // EDT
  double link_max_m = 70.0;                       // 3-D UAV-UGV distance
  double uav_pitch_rate_max = 0.5, uav_yaw_rate_max = 1.0, uav_pitch_max = 0.5;
  double ugv_steer_max = 0.6, ugv_steer_rate_max = 0.8, wheelbase_m = 2.5;
  // agplan's additions (docs/model.md §4); infinity switches a limit off.
  double ugv_lat_acc_max = 6.0;
  double uav_bank_max = 35.0 * M_PI / 180.0;

  void validate() const;  // throws std::invalid_argument naming the field
  // The optimiser's search box: |u_k| <= control_box()[k] for u = (a_uav, pitch_rate,
  // yaw_rate, a_ugv, steer_rate).
  std::array<double, kControlDim> control_box() const {
    return {uav_a_max, uav_pitch_rate_max, uav_yaw_rate_max, ugv_a_max, ugv_steer_rate_max};
  }
};

// beta_1..beta_5 of Eq. (4) and (10).
struct Weights {
  double b1 = 0.1, b2 = 0.1, b3 = 0.3, b4 = 0.2, b5 = 0.3;
  void validate() const;
};

// How much the optimiser tightens each bound so that its float plan passes the exact
// verifier; reported objectives use zero margins. The clearance margin covers the dip of
// the bilinear EDT between two states (the verifier checks the segments, the kernel the
// states): 0.1 m let a plan that cuts a bend at speed dip 0.3 m below it.
struct Margins {
  double band = 0.1, clearance = 0.4, nofly = 2.0, link = 0.2, lat = 0.05, bank = 0.005;
  static Margins zero() { return {0, 0, 0, 0, 0, 0}; }
  void validate() const;  // throws std::invalid_argument naming the field
};

struct Scenario {
  Vec3 start_uav{0, 0, 0}, goal_uav{0, 0, 0};
  Vec2 start_ugv{0, 0}, goal_ugv{0, 0};
  double heading_uav = 0.0, heading_ugv = 0.0;  // rad, x axis = 0
  // The rest of the initial state (at rest, level, wheels straight by default,
  // docs/model.md §2); non-zero when a plan continues another one, e.g. APSO's segments.
  double speed_uav = 0.0, pitch_uav = 0.0, speed_ugv = 0.0, steer_ugv = 0.0;
  int N = 500;                                  // steps
  double dt = 0.2;                              // s
  Limits limits;
  Weights weights;
  double penalty_weight = 1e6;   // per metre of constraint violation, summed over steps
  double terminal_weight = 1e7;  // Eq. (9), (14)
  void validate() const;
};

// The objective's terms (docs/discretisation.md), for one control sequence.
struct Terms {
  double F = 0, F_plain_sum = 0;
  double F_UAV_H = 0, F_UAV_E = 0, F_UAV_D = 0, F_UGV_E = 0, F_UGV_D = 0;
  double punish_uav = 0, punish_ugv = 0, punish_constraints = 0;
};

// Every term by the name result.json, the bindings and the NumPy reference use: the one
// list of those names (Python reads it as agplan._core.TERM_KEYS).
struct TermField {
  const char* key;
  double Terms::*value;
};
inline constexpr std::array<TermField, 10> kTermFields{{
    {"F", &Terms::F},
    {"F_plain_sum", &Terms::F_plain_sum},
    {"F_UAV_H", &Terms::F_UAV_H},
    {"F_UAV_E", &Terms::F_UAV_E},
    {"F_UAV_D", &Terms::F_UAV_D},
    {"F_UGV_E", &Terms::F_UGV_E},
    {"F_UGV_D", &Terms::F_UGV_D},
    {"punish_uav", &Terms::punish_uav},
    {"punish_ugv", &Terms::punish_ugv},
    {"punish_constraints", &Terms::punish_constraints},
}};

}  // namespace agplan
