// Forward simulation and objective in double precision: the exact path used for every
// reported number. The optimiser uses the same rollout in float (src/kernel_impl.hpp); the
// reported constraint penalty is the verifier's judgement of the states (src/evaluate.cpp).
#pragma once

#include "agplan/problem.hpp"
#include "agplan/route.hpp"
#include "agplan/world.hpp"

#include <string>
#include <utility>
#include <vector>

namespace agplan {

// The tolerances of the independent verifier (Python agplan.check.verify takes its
// defaults from here). The reported penalty charges a bound only beyond them, so that a
// plan the verifier accepts is never charged and one it rejects always is.
struct Tolerances {
  double bound = 1e-6;               // every bound is relaxed by this
  double substep = 0.5;              // m: geometry is sampled along segments this densely
  double consistency = 1e-3;         // m: displacement against v dt along the state's direction
  double angle_consistency = 1e-6;   // rad: heading change and roll against Eq. (1), (2)
  double start = 1e-3;               // m: first state against the scenario's start
  double start_state = 1e-6;         // speed, pitch, steering of the first state
  double goal = 1.0;                 // m: checked by the verifier; F charges a miss through
                                     // the terminal terms, not the penalty
  // Below this speed (m/s) a UGV counts as parked: its heading change is not a curvature
  // (which divides by the speed, and rounding noise over a zero speed is not one); Eq. (2)
  // still allows no turn, which the heading-consistency check holds it to.
  double parked_speed = 1e-3;
  long max_samples = 2000000;        // geometry samples along a whole trajectory, at most
};

// Summed excess of each verifier check (verify.CONSTRAINTS' codes that carry a bound), in
// the check's unit, before the penalty weight.
using Excess = std::vector<std::pair<std::string, double>>;

struct Rollout {
  MatrixRM uav;        // (N+1) x 7
  MatrixRM ugv;        // (N+1) x 5
  MatrixRM controls;   // N x 5, effective (after the kinematic clamps)
  VectorD roll_rate;   // N
  Terms terms;         // reported: the penalty as the verifier measures it
  // The objective the optimiser's kernel computes (states only, distance grids, margins),
  // in double: what the float path approximates.
  Terms optimiser_terms;
  Excess excess;
};

// controls: N x 5 commanded controls. Throws std::invalid_argument on a shape mismatch.
// `margins` tighten the bounds of both the optimiser's and the reported penalty.
// judged = false skips the verifier's judgement: terms are then the kernel's own.
Rollout simulate(const World& world, const Scenario& sc, const MatrixRM& controls,
                 const Margins& margins = Margins::zero(), bool judged = true);

struct StateEvaluation {
  MatrixRM controls;   // N x 5 by finite differences of the states, clipped to the box
  VectorD roll_rate;   // N, from the roll column (roll_{-1} = 0)
  Terms terms;
  Excess excess;
};

// The objective of finished states uav (N+1) x 7, ugv (N+1) x 5, whoever produced them:
// the controls by finite differences (the inverse of one Euler step) and Eq. (3)'s terms
// with the constraint penalty measured as the verifier measures it. Throws
// std::invalid_argument on a shape mismatch; non-finite states cost an infinite penalty.
StateEvaluation evaluate_states(const World& world, const Scenario& sc, const MatrixRM& uav,
                                const MatrixRM& ugv, const Margins& margins = Margins::zero());

// Eq. (3) of states with the effective controls and roll rates that produced them; the
// penalty is the verifier's judgement of the states (Tolerances). Used by simulate and
// evaluate_states, so that every reported F is judged the same way.
Terms judge(const World& world, const Scenario& sc, const MatrixRM& uav, const MatrixRM& ugv,
            const MatrixRM& controls, const VectorD& roll_rate, const Margins& margins,
            Excess* excess = nullptr);

// The tracker encoding in double: knots (K x 5, one column per TrackerChannel, clipped to
// tracker_box) turned into controls by the closed-loop tracker along `route`, recorded.
// Its `controls` reproduce its states through simulate().
Rollout simulate_tracker(const World& world, const Scenario& sc, const Route& route,
                         const TrackerConfig& cfg, const MatrixRM& knots,
                         const Margins& margins = Margins::zero(), bool judged = true);
// Throws std::invalid_argument naming the field when the tracker's inputs do not fit.
void check_knots(const Scenario& sc, const Route& route, const TrackerConfig& cfg,
                 const MatrixRM& knots);

// Float kernel, for tests and benchmarks: F of each of n control sequences given as an
// (n*N) x 5 matrix (sequence-major). Uses the fastest kernel this CPU supports.
std::vector<double> evaluate_fast(const World& world, const Scenario& sc,
                                  const MatrixRM& controls, const Margins& margins);

// The same for the tracker encoding: F of each of n knot sets given as an (n*K) x 5 matrix
// (set-major, clipped to tracker_box), through the swarm's own float tracker rollout.
// stop_early: finish each rollout once its plan stands still, as the swarm does (false:
// integrate every step of the horizon, the reference for that shortcut).
std::vector<double> evaluate_tracker_fast(const World& world, const Scenario& sc,
                                          const Route& route, const TrackerConfig& cfg,
                                          const MatrixRM& knots, const Margins& margins,
                                          bool stop_early = true);

// Name of the kernel variant chosen at run time ("avx512", "avx2" or "generic").
const char* kernel_isa();

}  // namespace agplan
