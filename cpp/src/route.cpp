#include "agplan/route.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace agplan {

namespace {
[[noreturn]] void bad(const std::string& field, const std::string& need, double got) {
  std::ostringstream s;
  s << field << " must be " << need << ", got " << got;
  throw std::invalid_argument(s.str());
}
}  // namespace

void Route::validate() const {
  if (!(ds >= 1e-3 && ds <= 1e3)) bad("route.ds", "in [1e-3, 1e3] m", ds);
  if (x.size() < 3) bad("route.x", "at least 3 samples", double(x.size()));
  const std::pair<const char*, const std::vector<double>*> arrays[] = {
      {"y", &y}, {"tx", &tx}, {"ty", &ty}, {"v_limit", &v_limit},
      {"width_left", &width_left}, {"width_right", &width_right}, {"ground", &ground},
      {"uav_x", &uav_x}, {"uav_y", &uav_y}, {"uav_tx", &uav_tx}, {"uav_ty", &uav_ty},
      {"uav_ratio", &uav_ratio}, {"uav_width_left", &uav_width_left},
      {"uav_width_right", &uav_width_right}};
  for (const auto& [name, a] : arrays)
    if (a->size() != x.size())
      bad(std::string("route.") + name + " length", "that of route.x (" +
          std::to_string(x.size()) + ")", double(a->size()));
  for (const auto& [name, a] : arrays)
    for (double v : *a)
      if (!std::isfinite(v)) bad(std::string("route.") + name, "finite", v);
  // The float kernel holds these: keep them far inside its range.
  for (const auto* a : {&x, &y, &uav_x, &uav_y})
    for (double v : *a)
      if (!(std::abs(v) <= 1e7)) bad("route coordinates", "finite and within 1e7 m", v);
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (v_limit[k] < 0) bad("route.v_limit", ">= 0", v_limit[k]);
    if (width_left[k] < 0 || width_right[k] < 0)
      bad("route.width_left/width_right", ">= 0", std::min(width_left[k], width_right[k]));
    if (uav_width_left[k] < 0 || uav_width_right[k] < 0)
      bad("route.uav_width_left/uav_width_right", ">= 0",
          std::min(uav_width_left[k], uav_width_right[k]));
  }
}

void TrackerConfig::validate() const {
  if (knots < 2 || knots > 64) bad("knots", "in [2, 64]", knots);  // detail::kMaxKnots
  if (!(lead_max >= 0 && lead_max <= 1e4)) bad("lead_max", "in [0, 1e4] m", lead_max);
  if (!(offset_max >= 0 && offset_max <= 1)) bad("offset_max", "in [0, 1]", offset_max);
  if (!(lost_clearance >= 0 && lost_clearance <= 1e4)) bad("lost_clearance", "in [0, 1e4] m", lost_clearance);
  if (!(std::isfinite(speed_min) && speed_min > 0)) bad("speed_min", "finite and > 0", speed_min);
  if (!(speed_max >= speed_min && speed_max <= 100)) bad("speed_max", "in [speed_min, 100]", speed_max);
  if (!(accel_fraction > 0 && accel_fraction <= 1)) bad("accel_fraction", "in (0, 1]", accel_fraction);
  if (!(lat_fraction > 0 && lat_fraction <= 1)) bad("lat_fraction", "in (0, 1]", lat_fraction);
  if (!(bank_fraction > 0 && bank_fraction <= 1)) bad("bank_fraction", "in (0, 1]", bank_fraction);
  const std::pair<const char*, double> positive[] = {
      {"stop_brake", stop_brake}, {"uav_stop_brake", uav_stop_brake}, {"speed_gain", speed_gain},
      {"uav_gain", uav_gain}, {"yaw_gain", yaw_gain}, {"climb_gain", climb_gain}};
  for (const auto& [name, v] : positive)
    if (!(v >= 1e-3 && v <= 1e6)) bad(name, "in [1e-3, 1e6]", v);
}

Index tracker_sets(const TrackerConfig& cfg, const MatrixRM& knots) {
  const int K = cfg.knots;
  if (knots.cols() != kTrackerChannels || knots.rows() == 0 || knots.rows() % K != 0) {
    std::ostringstream s;
    s << "knots must be (n*K) x 5 with K = " << K << ", got " << knots.rows() << " x "
      << knots.cols();
    throw std::invalid_argument(s.str());
  }
  // A NaN passes the clip to the box unchanged (every comparison with it is false) and
  // would be evaluated as whatever the kernel makes of it.
  for (Index i = 0; i < knots.rows(); ++i)
    for (Index c = 0; c < knots.cols(); ++c)
      if (!std::isfinite(knots(i, c))) {
        std::ostringstream s;
        s << "knots[" << i << "][" << c << "] must be finite, got " << knots(i, c);
        throw std::invalid_argument(s.str());
      }
  return knots.rows() / K;
}

TrackerBox tracker_box(const TrackerConfig& c, const Limits& L, const Margins& m) {
  TrackerBox b;
  b.lo[kUgvSpeed] = c.speed_min;
  b.hi[kUgvSpeed] = c.speed_max;
  b.lo[kUgvOffset] = -c.offset_max; b.hi[kUgvOffset] = c.offset_max;
  b.lo[kUavLead] = -c.lead_max; b.hi[kUavLead] = c.lead_max;
  b.lo[kUavOffset] = -c.offset_max; b.hi[kUavOffset] = c.offset_max;
  // Inside the band by its margin and half a metre more, for the height loop's transients.
  const double lo = L.h_min_m + m.band + 0.5, hi = L.h_max_m - m.band - 0.5;
  b.lo[kUavHeight] = std::min(lo, 0.5 * (L.h_min_m + L.h_max_m));
  b.hi[kUavHeight] = std::max(hi, 0.5 * (L.h_min_m + L.h_max_m));
  return b;
}

}  // namespace agplan
