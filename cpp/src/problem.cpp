// Validation of the problem's structs: the one place where the bounds on a scenario are
// checked. Messages name each field as the Python user writes it (limits.h_min_m,
// weights.b1, start_uav, ...) and print the value that failed, never a derived one.
#include "agplan/problem.hpp"

#include <charconv>
#include <stdexcept>

namespace agplan {

namespace {

// Shortest text that reads back as the same double ("0.1", "45", "inf", "nan").
std::string text(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

template <class Vec>
std::string text(const Vec& p) {
  std::string s = "(";
  for (Index k = 0; k < p.size(); ++k) s += (k ? ", " : "") + text(p[k]);
  return s + ")";
}

[[noreturn]] void fail(const std::string& field, const std::string& need, const std::string& got) {
  throw std::invalid_argument(field + " must be " + need + ", got " + got);
}

void positive(const char* field, double v) {
  if (!(std::isfinite(v) && v > 0)) fail(std::string("limits.") + field, "finite and > 0", text(v));
}

void nonnegative(const std::string& field, double v) {
  if (!(std::isfinite(v) && v >= 0)) fail(field, "finite and >= 0", text(v));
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
  if (!(ugv_lat_acc_max > 0)) fail("limits.ugv_lat_acc_max", "> 0 (inf disables it)", text(ugv_lat_acc_max));
  if (!(uav_bank_max > 0)) fail("limits.uav_bank_max", "> 0 (inf disables it)", text(uav_bank_max));
  // The model takes tan and sec of these angles.
  if (!(uav_pitch_max < M_PI / 2)) fail("limits.uav_pitch_max", "below pi/2 rad", text(uav_pitch_max));
  if (!(ugv_steer_max < M_PI / 2)) fail("limits.ugv_steer_max", "below pi/2 rad", text(ugv_steer_max));
  if (!(h_min_m < h_max_m))
    fail("limits.h_min_m", "below limits.h_max_m (" + text(h_max_m) + ")", text(h_min_m));
}

void Weights::validate() const {
  const double b[5] = {b1, b2, b3, b4, b5};
  double sum = 0;
  for (int i = 0; i < 5; ++i) {
    nonnegative("weights.b" + std::to_string(i + 1), b[i]);
    sum += b[i];
  }
  if (std::abs(sum - 1.0) > 1e-6) {
    const Eigen::Matrix<double, 5, 1> all(b1, b2, b3, b4, b5);
    throw std::invalid_argument("weights b1..b5 must sum to 1 (Eq. 18), got " + text(all) +
                                ", summing to " + text(sum));
  }
}

void Margins::validate() const {
  nonnegative("margins.band", band);
  nonnegative("margins.clearance", clearance);
  nonnegative("margins.nofly", nofly);
  nonnegative("margins.link", link);
  nonnegative("margins.lat", lat);
  nonnegative("margins.bank", bank);
}

void Scenario::validate() const {
  if (N <= 0) fail("N", "a positive integer", std::to_string(N));
  if (!(std::isfinite(dt) && dt > 0)) fail("dt", "finite and > 0", text(dt));
  nonnegative("penalty_weight", penalty_weight);
  nonnegative("terminal_weight", terminal_weight);
  if (!std::isfinite(heading_uav)) fail("heading_uav", "finite", text(heading_uav));
  if (!std::isfinite(heading_ugv)) fail("heading_ugv", "finite", text(heading_ugv));
  limits.validate();
  weights.validate();
  // The rest of the start state lies inside the bounds the kinematics clamp to.
  const auto within = [](const char* field, double v, double lo, double hi) {
    if (!(std::isfinite(v) && v >= lo && v <= hi))
      fail(field, "finite and in [" + text(lo) + ", " + text(hi) + "]", text(v));
  };
  within("speed_uav", speed_uav, 0.0, limits.uav_v_max);
  within("pitch_uav", pitch_uav, -limits.uav_pitch_max, limits.uav_pitch_max);
  within("speed_ugv", speed_ugv, 0.0, limits.ugv_v_max);
  within("steer_ugv", steer_ugv, -limits.ugv_steer_max, limits.ugv_steer_max);
  if (!start_uav.allFinite()) fail("start_uav", "finite", text(start_uav));
  if (!goal_uav.allFinite()) fail("goal_uav", "finite", text(goal_uav));
  if (!start_ugv.allFinite()) fail("start_ugv", "finite", text(start_ugv));
  if (!goal_ugv.allFinite()) fail("goal_ugv", "finite", text(goal_ugv));
}

}  // namespace agplan
