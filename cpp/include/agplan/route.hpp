// The route of a scenario and the tracker encoding of the swarm (docs/tracker.md).
//
// A route is computed once per scenario (Python: agplan's route builder) and sampled every
// `ds` metres of the UGV's road path: the centreline with its tangent, the UGV speed limit
// that the lateral-acceleration and braking limits imply along it, the free width either
// side, and the UAV's corridor round the no-fly zones at the same sample (the same index is
// the same moment of the journey). A particle of the tracker encoding is a few knots per
// channel along this route; a closed-loop tracker turns them into each step's controls.
#pragma once

#include "agplan/problem.hpp"

#include <array>

#include <vector>

namespace agplan {

struct Route {
  double ds = 1.0;  // metres between samples; sample k lies at arc length k * ds
  // UGV centreline, unit tangent, speed limit (m/s), free width left / right of the
  // centreline (m, how far the centre of the UGV may go and keep its clearance).
  std::vector<double> x, y, tx, ty, v_limit, width_left, width_right;
  // The ground under the centreline (m): the UAV's band is measured from it.
  std::vector<double> ground;
  // UAV corridor at the same samples, its unit tangent, metres of corridor per metre of
  // road, and its free width either side (terrain low enough, no-fly zones clear).
  std::vector<double> uav_x, uav_y, uav_tx, uav_ty, uav_ratio, uav_width_left, uav_width_right;

  Index size() const { return Index(x.size()); }
  double length() const { return x.empty() ? 0.0 : double(x.size() - 1) * ds; }
  void validate() const;  // throws std::invalid_argument naming the field
};

// Channels of a tracker particle, K knots each, stored channel-major: d = channel * K + j,
// knot j at arc length j * length / (K - 1).
enum TrackerChannel {
  kUgvSpeed = 0,    // UGV speed, a multiple of the route's limit there
  kUgvOffset = 1,   // UGV lateral offset, a fraction of the free width (left > 0)
  kUavLead = 2,     // UAV's lead along the corridor over the UGV (m)
  kUavOffset = 3,   // UAV lateral offset, a fraction of the corridor's free width
  kUavHeight = 4,   // UAV height over the ground under the UGV (m)
  kTrackerChannels = 5,
};

struct TrackerConfig {
  int knots = 16;                 // K per channel
  double lead_max = 40.0;         // |UAV lead| bound (m)
  double offset_max = 0.9;        // |offset| bound, as a fraction of the free width
  double speed_min = 0.2, speed_max = 3.0;  // bounds of the speed knots (x route limit)
  // Fractions of the limits the tracker commands, so that its transients stay inside
  // the verifier's bounds.
  double accel_fraction = 0.9;    // of ugv_a_max / uav_a_max
  double stop_brake = 7.0;        // m/s^2 of the UGV's final approach
  double uav_stop_brake = 10.0;   // m/s^2 of the UAV's
  double lat_fraction = 0.97;     // of ugv_lat_acc_max, the steering clamp
  double bank_fraction = 0.95;    // of uav_bank_max, the yaw-rate clamp
  double speed_gain = 3.0;        // 1/s, speed loops
  double uav_gain = 0.5;          // 1/s, UAV position loop (carrot)
  double yaw_gain = 2.0;          // 1/s, UAV heading loop
  double climb_gain = 0.8;        // 1/s, UAV height loop
  // The UGV has run off its road once its clearance (distance to undrivable ground) is
  // below this: the tracker then stops both vehicles (docs/tracker.md).
  double lost_clearance = 1.0;
  void validate() const;
};

// The search box of each channel, from the tracker's bounds and the scenario's limits.
struct TrackerBox {
  std::array<double, kTrackerChannels> lo{}, hi{};
};
TrackerBox tracker_box(const TrackerConfig& cfg, const Limits& limits, const Margins& margins);

// How many knot sets an (n*K) x 5 matrix holds (set-major); throws std::invalid_argument
// naming `knots` when it is not whole sets of cfg.knots rows.
Index tracker_sets(const TrackerConfig& cfg, const MatrixRM& knots);

class World;
// F of each of n knot sets ((n*K) x 5, set-major, clipped to tracker_box) by the swarm's
// own evaluation (cpp/src/pso.cpp): the float tracker rollout in passes, the sets still
// moving regrouped into full blocks after each, on `threads` threads (0: every CPU this
// process may use). The same F on any number of threads; a set's F may differ in its last
// float digits from evaluate_tracker_fast's, which runs each block to its end.
std::vector<double> evaluate_tracker_batch(const World& world, const Scenario& sc,
                                           const Route& route, const TrackerConfig& cfg,
                                           const MatrixRM& knots, const Margins& margins,
                                           int threads = 0);

}  // namespace agplan
