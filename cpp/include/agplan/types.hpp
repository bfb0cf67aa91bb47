// Shared types of the agplan core: Eigen aliases, sizes, the status enum.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>

namespace agplan {

using Index = std::ptrdiff_t;
// Row-major so that a (rows x cols) grid maps 1:1 onto a C-ordered NumPy array.
using GridD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using GridF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using GridB = Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// One row per time step: controls (N x 5), UAV states (N+1 x 7), UGV states (N+1 x 5).
using MatrixRM = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using VectorD = Eigen::VectorXd;

// Per-step decision variables u_i = (a_uav, pitch_rate, yaw_rate, a_ugv, steer_rate).
constexpr int kControlDim = 5;
constexpr int kUavStateDim = 7;  // x, y, z, v, roll, pitch, yaw
constexpr int kUgvStateDim = 5;  // x, y, v, heading, steer
constexpr double kGravity = 9.81;
// The most escort pairs one fleet request holds (FleetRequest, agplan/fleet.hpp): the
// swarm's box has 5 channels a pair.
constexpr int kFleetMaxPairs = 16;

// How a planner run ended. Feasibility is not part of it: only the independent verifier
// decides that (Python agplan.verify).
enum class Status {
  kSolved,        // ran to its iteration budget (or converged) and returns its best plan
  kTimeout,       // the time budget ran out; the best plan so far is returned
  kInterrupted,   // cancelled by the caller (Ctrl-C); the best plan so far is returned
  kInvalidInput,  // the request failed validation; nothing was planned
  kNoSolution,    // the planner found no plan at all (e.g. no tree branch reached the goal)
};

inline const char* to_string(Status s) {
  switch (s) {
    case Status::kSolved: return "solved";
    case Status::kTimeout: return "timeout";
    case Status::kInterrupted: return "interrupted";
    case Status::kInvalidInput: return "invalid_input";
    case Status::kNoSolution: return "no_solution";
  }
  return "unknown";
}

// True when the run produced a plan worth verifying (it may still be infeasible).
inline bool has_plan(Status s) {
  return s == Status::kSolved || s == Status::kTimeout || s == Status::kInterrupted;
}

}  // namespace agplan
