#include "agplan/problem.hpp"

#include <sstream>
#include <stdexcept>

namespace agplan {

namespace {

[[noreturn]] void fail(const std::string& field, double value, const char* need) {
  std::ostringstream s;
  s << field << " must be " << need << ", got " << value;
  throw std::invalid_argument(s.str());
}

void positive(const char* field, double v) {
  if (!(std::isfinite(v) && v > 0)) fail(std::string("limits.") + field, v, "finite and > 0");
}

}  // namespace

void Limits::validate() const {
  positive("uav_v_max", uav_v_max);
  positive("ugv_v_max", ugv_v_max);
  positive("uav_a_max", uav_a_max);
  positive("ugv_a_max", ugv_a_max);
  positive("h_min_m", h_min_m);
  positive("h_max_m", h_max_m);
  positive("uav_clearance_m", uav_clearance_m);
  positive("ugv_clearance_m", ugv_clearance_m);
  positive("link_max_m", link_max_m);
  positive("uav_pitch_rate_max", uav_pitch_rate_max);
  positive("uav_yaw_rate_max", uav_yaw_rate_max);
  positive("uav_pitch_max", uav_pitch_max);
  positive("ugv_steer_max", ugv_steer_max);
  positive("ugv_steer_rate_max", ugv_steer_rate_max);
  positive("wheelbase_m", wheelbase_m);
  if (!(ugv_lat_acc_max > 0)) fail("limits.ugv_lat_acc_max", ugv_lat_acc_max, "> 0 (inf disables it)");
  if (!(uav_bank_max > 0)) fail("limits.uav_bank_max", uav_bank_max, "> 0 (inf disables it)");
  if (!(h_min_m < h_max_m)) fail("limits.h_min_m", h_min_m, "below limits.h_max_m");
}

void Weights::validate() const {
  const double b[5] = {b1, b2, b3, b4, b5};
  double sum = 0;
  for (int i = 0; i < 5; ++i) {
    if (!(std::isfinite(b[i]) && b[i] >= 0)) fail("weights.b" + std::to_string(i + 1), b[i], "finite and >= 0");
    sum += b[i];
  }
  if (std::abs(sum - 1.0) > 1e-6) fail("the sum of weights", sum, "1 (Eq. 18)");
}

void Scenario::validate() const {
  if (!start_uav.allFinite()) fail("start_uav", start_uav.sum(), "finite");
  if (!goal_uav.allFinite()) fail("goal_uav", goal_uav.sum(), "finite");
  if (!start_ugv.allFinite()) fail("start_ugv", start_ugv.sum(), "finite");
  if (!goal_ugv.allFinite()) fail("goal_ugv", goal_ugv.sum(), "finite");
  if (!std::isfinite(heading_uav)) fail("heading_uav", heading_uav, "finite");
  if (!std::isfinite(heading_ugv)) fail("heading_ugv", heading_ugv, "finite");
  const auto within = [](const char* name, double v, double lo, double hi) {
    if (!(std::isfinite(v) && v >= lo && v <= hi))
      fail(name, v, "finite and within its limit (speed in [0, v_max], |angle| <= max)");
  };
  within("speed_uav", speed_uav, 0.0, limits.uav_v_max);
  within("pitch_uav", pitch_uav, -limits.uav_pitch_max, limits.uav_pitch_max);
  within("speed_ugv", speed_ugv, 0.0, limits.ugv_v_max);
  within("steer_ugv", steer_ugv, -limits.ugv_steer_max, limits.ugv_steer_max);
  if (N <= 0) fail("N", N, "> 0");
  if (!(std::isfinite(dt) && dt > 0)) fail("dt", dt, "finite and > 0");
  if (!(std::isfinite(penalty_weight) && penalty_weight >= 0)) fail("penalty_weight", penalty_weight, "finite and >= 0");
  if (!(std::isfinite(terminal_weight) && terminal_weight >= 0)) fail("terminal_weight", terminal_weight, "finite and >= 0");
  limits.validate();
  weights.validate();
}

}  // namespace agplan
