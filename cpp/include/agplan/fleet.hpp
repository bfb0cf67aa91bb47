// A fleet's joint objective in the core (docs/fleet.md): escort pairs (one UAV and the UGV
// it escorts, each pair its own scenario, route and tracker), every pair's K x 5 tracker
// knots side by side in one particle, and one swarm over them. The objective is the sum of
// the pairs' F plus, at penalty_weight per metre, what the pairs do to each other: UAV-UAV
// (3-D) and UGV-UGV (2-D) separation shortfall at each step's exact closest approach, the
// extra links' excess at the states, and the motion a start delay would cut off.
#pragma once

#include "agplan/planner.hpp"

#include <limits>
#include <string>
#include <vector>

namespace agplan {

struct FleetPair {
  Scenario scenario;           // the pair's own (headings resolved), as plan() judges it
  const Route* route = nullptr;
  TrackerConfig tracker;
  int delay = 0;               // steps the pair waits at its start (the plan shifted in time)
};

// Vehicle v of a fleet request: 2k the UAV of pair k, 2k + 1 its UGV.
struct FleetLink {
  int a = 0, b = 0;            // vehicles
  double max_m = 70.0;         // 3-D distance at most this (a UGV's z: the ground under it)
};

// What the pairs do to each other, in metres (charged penalty_weight each): separation
// shortfall summed over the steps, link excess summed over the states, and for a delayed
// pair the distance of its last `delay` states from its final one (the shift cuts them).
struct FleetMetres {
  double separation = 0, links = 0, slack = 0;
  double total() const { return separation + links + slack; }
};

struct FleetRequest {
  const World* world = nullptr;
  std::vector<FleetPair> pairs;
  std::vector<FleetLink> links;
  double uav_separation_m = 10.0, ugv_separation_m = 10.0;
  // The optimiser's widening of the separation and tightening of the links (the exact
  // judgement at the end uses neither: the verifier's measure).
  double separation_margin_m = 0.5, link_margin_m = 0.2;
  double penalty_weight = 1e6;
  Margins margins;             // every pair's optimiser margins
  PsoConfig swarm;             // encoding and tracker are not read: each pair has its own
  // Particles to seed the search with, K x 5P (pair k's knots in columns 5k .. 5k+4). With
  // jitter > 0 the particles past them are initial[0] moved by up to jitter times each
  // channel's range (uniform, clipped), else uniform in the box as the pair's swarm.
  std::vector<MatrixRM> initial;
  double jitter = 0.0;
  double time_limit_s = std::numeric_limits<double>::infinity();
  Progress* progress = nullptr;
  void validate() const;       // throws std::invalid_argument naming the field
};

struct FleetPlanOutput {
  Status status = Status::kNoSolution;
  std::string message;
  MatrixRM knots;                  // K x 5P of the plan returned
  std::vector<MatrixRM> controls;  // per pair, N x 5 effective controls of its rollout
  std::vector<Terms> pair_terms;   // per pair, reported (double, no margins, judged)
  // Reported: sum of the pairs' F plus penalty_weight times the metres without margins:
  // the separation as the verifier measures it (each step's exact closest approach), the
  // extra links at the states only, where the verifier also samples inside each step, so
  // a link broken between two states is not charged here (the caller's fleet verifier,
  // which decides, sees it). `metres` with the optimiser's margins.
  double best_cost = std::numeric_limits<double>::infinity();
  FleetMetres reported, metres;
  // The same of initial[0] (when given), for the caller's comparison.
  double start_cost = std::numeric_limits<double>::infinity();
  FleetMetres start_reported, start_metres;
  std::vector<double> history;     // exact cost (optimiser's measure) per iteration
  long iterations = 0, evaluations = 0;
  double runtime_s = 0;
  std::vector<std::pair<std::string, double>> profile;
};

// AIWPSO (or standard PSO) over the fleet's knots. Never throws for a well-formed request:
// bad input gives kInvalidInput with a message naming the field. Same seed, same result
// whatever the threads.
class FleetSwarmPlanner {
 public:
  FleetPlanOutput plan(const FleetRequest& request) const;
};

// The exact (double) measure of a fleet's knots (K x 5P): each pair's rollout judged
// (margins zero, as reported) or with the optimiser's margins, and the metres between
// them; `F` the sum of the pairs' F plus penalty_weight times the metres.
struct FleetEvaluation {
  double F = 0;
  FleetMetres metres;
  std::vector<Rollout> pairs;
};
FleetEvaluation evaluate_fleet(const FleetRequest& request, const MatrixRM& knots, bool judged);

// The float kernel's F of each of n fleet particles ((n*K) x 5P, set-major), through the
// swarm's own passes and traces: for tests.
std::vector<double> evaluate_fleet_fast(const FleetRequest& request, const MatrixRM& knots);

}  // namespace agplan
