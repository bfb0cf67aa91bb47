// Forward simulation and objective in double precision: the exact path used for every
// reported number. The optimiser uses the same code in float (src/kernel_impl.hpp).
#pragma once

#include "agplan/problem.hpp"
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

// Float kernel, for tests and benchmarks: F of each of n control sequences given as an
// (n*N) x 5 matrix (sequence-major). Uses the fastest kernel this CPU supports.
std::vector<double> evaluate_fast(const World& world, const Scenario& sc,
                                  const MatrixRM& controls, const Margins& margins);

// Name of the kernel variant chosen at run time ("avx512", "avx2" or "generic").
const char* kernel_isa();

}  // namespace agplan
