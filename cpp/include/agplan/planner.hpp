// The planner interface every algorithm implements, and the swarm planners (AIWPSO and
// standard PSO, Sec. 4.3 and 5.2 of the paper).
#pragma once

#include "agplan/model.hpp"
#include "agplan/problem.hpp"
#include "agplan/route.hpp"
#include "agplan/world.hpp"

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace agplan {

// Termination as data (cf. OMPL's PlannerTerminationCondition): the caller may cancel from
// another thread and read the progress while the planner runs without the GIL.
struct Progress {
  std::atomic<bool> cancel{false};
  std::atomic<long> iteration{0};
  std::atomic<double> best_cost{std::numeric_limits<double>::infinity()};
};

struct PlanRequest {
  const World* world = nullptr;
  Scenario scenario;
  Margins margins;                   // the optimiser's tightening of every bound
  // Particles to seed the search with: N x 5 control sequences (controls encoding) or
  // K x 5 knots (tracker encoding).
  std::vector<MatrixRM> initial;
  const Route* route = nullptr;      // required by the tracker encoding
  double time_limit_s = std::numeric_limits<double>::infinity();
  Progress* progress = nullptr;      // optional
};

struct PlanOutput {
  Status status = Status::kNoSolution;
  MatrixRM controls;                 // N x 5 commanded controls of the best plan
  MatrixRM knots;                    // K x 5 knots of the best plan (tracker encoding)
  // Exact (double) cost of the best plan, with the request's margins.
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<double> history;       // that cost after initialisation and each iteration
  // With PsoConfig::swarm_terms: n x kTermFields.size(), row p the reported terms (double,
  // no margins, the verifier's penalty) of particle p's personal best when the run ended.
  MatrixRM swarm_terms;
  long iterations = 0;
  long evaluations = 0;
  double runtime_s = 0;
  std::string message;
  // Where the time went, in seconds (keys are planner-specific). The swarm planners report
  // wall time of setup, init_evaluate and serial (inertia, global best), CPU time summed
  // over threads of iterate (update + rollout) and keep_best, and the thread count.
  std::vector<std::pair<std::string, double>> profile;
};

class Planner {
 public:
  virtual ~Planner() = default;
  virtual std::string name() const = 0;
  // Never throws for a well-formed request; bad input gives kInvalidInput and a message.
  virtual PlanOutput plan(const PlanRequest& request) = 0;
};

// What a particle is: the paper's per-step controls (Sec. 4.5, D = 5N), or knots along the
// route turned into controls by a closed-loop tracker (agplan's default, docs/tracker.md).
enum class Encoding { kControls, kTracker };

struct PsoConfig {
  int particles = 600;         // n, Table 2
  int iterations = 1000;       // K, Table 2
  double c1 = 2.0, c2 = 2.0;   // Table 2
  double w_max = 0.9, w_min = 0.4;
  bool adaptive_inertia = true;  // false: standard PSO with w = w_fixed
  double w_fixed = 0.9;
  // |V_d| <= velocity_clamp * (ub_d - lb_d): the paper clamps but gives no value.
  double velocity_clamp = 0.2;
  Encoding encoding = Encoding::kTracker;
  TrackerConfig tracker;       // the tracker encoding's knots and gains
  int exact_candidates = 16;   // best personal bests re-simulated in double at the end
  // Also hand back every particle's personal-best terms (PlanOutput::swarm_terms), e.g.
  // for the final swarm's Pareto front (Fig. 9): n more exact rollouts at the end.
  bool swarm_terms = false;
  int threads = 0;             // 0: all cores
  std::uint64_t seed = 0;
  void validate() const;
};

// AIWPSO (Eq. 24-26); with adaptive_inertia = false, the standard PSO of Experiment 5.
class SwarmPlanner final : public Planner {
 public:
  explicit SwarmPlanner(PsoConfig config) : config_(config) {}
  std::string name() const override { return config_.adaptive_inertia ? "aiwpso" : "pso"; }
  PlanOutput plan(const PlanRequest& request) override;
  const PsoConfig& config() const { return config_; }

 private:
  PsoConfig config_;
};

}  // namespace agplan
