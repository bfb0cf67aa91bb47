// RRT* baseline of the paper (Sec. 5.5, docs/model.md §7) on OMPL 1.5: the UGV's tree on
// the drivable cells; its path is the result (planner "rrtstar" tracks it with the
// swarm's tracker, which flies the UAV too). Every tree edge is 10 steps (2 s) of a
// proportional controller toward the sampled state, checked at every step.
#pragma once

#include "agplan/planner.hpp"

#include <cstdint>
#include <string>

namespace agplan::baselines {

struct RrtStarConfig {
  // Budget: the tree grows until `iterations` samples or `time_limit_s` (whichever
  // comes first). Only an iteration-bound run is reproducible: the time limit cuts at a
  // machine-dependent point.
  long iterations = 200000;
  // A tree whose branches have not reached the goal after `iterations` samples grows on,
  // until the first does or `max_iterations` samples (when larger): which seeds need more
  // samples is a matter of chance, and a tree that found a path is stopped at `iterations`
  // as before, so each seed still gives one plan.
  long max_iterations = 0;
  double time_limit_s = 10.0;
  // Samples farther than `range` (m) from the tree are pulled in to this distance. An edge
  // covers at most v_edge * 10 dt, so this also caps the edge length.
  double range = 40.0;
  double goal_bias = 0.05;          // probability that a sample is the goal
  // m: a node this close to the goal reaches it; the last edge of the plan is then bent
  // onto the goal exactly (the gap spread over the edge, checked by the verifier).
  double goal_tolerance = 6.0;
  int steps_per_edge = 10;
  double dt = 0.2;                  // s, the controller's step (not the plan's Δt)
  // Proportional gains (1/s): steering toward the pure-pursuit arc through the target,
  // speed toward the speed that covers the remaining distance in the edge.
  double k_steer = 4.0, k_speed = 1.5;
  // Speed (m/s) the curvature limits are evaluated at.
  double ugv_speed = 10.0;
  // A rewired edge must land this close to the child it connects to (position m, heading
  // rad); a new node is the controller's landing state itself.
  double land_tolerance = 0.5, land_heading_tolerance = 0.1;
  std::uint64_t seed = 1;
  void validate() const;  // throws std::invalid_argument naming the field
};

struct RrtStarOutput {
  Status status = Status::kNoSolution;
  MatrixRM ugv_path;             // the controller trajectory the tree found (rows: x, y)
  double ugv_length = 0;         // m, the tree's path cost
  // The tree's best path length (m) after every improvement, as RRT* found them.
  std::vector<double> ugv_history;
  long ugv_iterations = 0, ugv_nodes = 0;
  double ugv_runtime_s = 0, runtime_s = 0;
  std::string message;
};

class RrtStarPlanner {
 public:
  explicit RrtStarPlanner(RrtStarConfig config);
  std::string name() const { return "rrtstar"; }
  // Never throws for a well-formed request; bad input gives kInvalidInput and a message.
  // Uses request.world, scenario, margins (the tightening of every bound), time_limit_s
  // (the whole run, on top of the per-stage budget) and progress (cancel).
  RrtStarOutput plan(const PlanRequest& request) const;
  const RrtStarConfig& config() const { return config_; }

 private:
  RrtStarConfig config_;
};

}  // namespace agplan::baselines
