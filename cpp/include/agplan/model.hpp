// Forward simulation and objective in double precision: the exact path used for every
// reported number. The optimiser uses the same code in float (src/kernel_impl.hpp).
#pragma once

#include "agplan/problem.hpp"
#include "agplan/route.hpp"
#include "agplan/world.hpp"

#include <vector>

namespace agplan {

struct Rollout {
  MatrixRM uav;        // (N+1) x 7
  MatrixRM ugv;        // (N+1) x 5
  MatrixRM controls;   // N x 5, effective (after the kinematic clamps)
  VectorD roll_rate;   // N
  Terms terms;
};

// controls: N x 5 commanded controls. Throws std::invalid_argument on a shape mismatch.
Rollout simulate(const World& world, const Scenario& sc, const MatrixRM& controls,
                 const Margins& margins = Margins::zero());

// The tracker encoding in double: knots (K x 5, one column per TrackerChannel, clipped to
// tracker_box) turned into controls by the closed-loop tracker along `route`, recorded.
// Its `controls` reproduce its states through simulate().
Rollout simulate_tracker(const World& world, const Scenario& sc, const Route& route,
                         const TrackerConfig& cfg, const MatrixRM& knots,
                         const Margins& margins = Margins::zero());
// Throws std::invalid_argument naming the field when the tracker's inputs do not fit.
void check_knots(const Scenario& sc, const Route& route, const TrackerConfig& cfg,
                 const MatrixRM& knots);

// Float kernel, for tests and benchmarks: F of each of n control sequences given as an
// (n*N) x 5 matrix (sequence-major). Uses the fastest kernel this CPU supports.
std::vector<double> evaluate_fast(const World& world, const Scenario& sc,
                                  const MatrixRM& controls, const Margins& margins);

// Name of the kernel variant chosen at run time ("avx512", "avx2" or "generic").
const char* kernel_isa();

}  // namespace agplan
