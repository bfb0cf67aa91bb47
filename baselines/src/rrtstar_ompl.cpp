// RRT* baseline (docs/model.md §7) on OMPL 1.5's geometric RRTstar.
//
// Why geometric RRT* and not a control-based planner: the paper's baseline rewires on path
// length, which needs a two-point steering function, and OMPL's control planners (RRT,
// SST, KPIECE, PDST) do not rewire. The steering function here is the proportional
// controller itself: an edge a -> b is 10 controller steps (2 s) from a toward b, checked
// at every step, and it "reaches" b when it lands within a tolerance of b's pose. A new
// node is the landing state of its first edge exactly (the motion validator writes it into
// the sample OMPL is about to copy), so only rewired edges carry a landing gap, which the
// dense path spreads over the edge (at most land_tolerance, covered by the clearances).
//
// The tree is the UGV's only: planner "rrtstar" (python/agplan/planners/rrtstar.py)
// follows its path with the swarm's closed-loop tracker, which also flies the UAV.
#include "agplan_baselines/rrtstar.hpp"

#include <ompl/base/OptimizationObjective.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/goals/GoalRegion.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace agplan::baselines {

void RrtStarConfig::validate() const {
  auto fail = [](const std::string& field, double v, const char* need) {
    std::ostringstream s;
    s << field << " " << need << ", got " << v;
    throw std::invalid_argument(s.str());
  };
  if (iterations < 1) fail("iterations", double(iterations), "must be >= 1");
  if (max_iterations < 0) fail("max_iterations", double(max_iterations), "must be >= 0");
  if (!(time_limit_s > 0)) fail("time_limit_s", time_limit_s, "must be > 0");
  if (!(range > 0) || !std::isfinite(range)) fail("range", range, "must be finite and > 0");
  if (!(goal_bias >= 0 && goal_bias <= 1)) fail("goal_bias", goal_bias, "must be in [0, 1]");
  if (!(goal_tolerance > 0) || !std::isfinite(goal_tolerance))
    fail("goal_tolerance", goal_tolerance, "must be finite and > 0");
  if (steps_per_edge < 1) fail("steps_per_edge", steps_per_edge, "must be >= 1");
  if (!(dt > 0) || !std::isfinite(dt)) fail("dt", dt, "must be finite and > 0");
  if (!(k_steer > 0) || !std::isfinite(k_steer)) fail("k_steer", k_steer, "must be finite and > 0");
  if (!(k_speed > 0) || !std::isfinite(k_speed)) fail("k_speed", k_speed, "must be finite and > 0");
  if (!(ugv_speed > 0) || !std::isfinite(ugv_speed)) fail("ugv_speed", ugv_speed, "must be finite and > 0");
  if (!(land_tolerance > 0) || !std::isfinite(land_tolerance))
    fail("land_tolerance", land_tolerance, "must be finite and > 0");
  if (!(land_heading_tolerance > 0) || !std::isfinite(land_heading_tolerance))
    fail("land_heading_tolerance", land_heading_tolerance, "must be finite and > 0");
}

namespace {

// A sample's heading is free until the controller lands on it (outside [-pi, pi]).
constexpr double kFree = 100.0;

double wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

// Positions plus a heading as the last coordinate. The distance (and so the path-length
// objective and the neighbourhoods) is over the positions; the heading is matched by the
// motion validator. Interpolation leaves the heading free: the controller decides it.
class PoseSpace : public ob::RealVectorStateSpace {
 public:
  explicit PoseSpace(unsigned npos) : ob::RealVectorStateSpace(npos + 1), npos_(npos) {}
  double distance(const ob::State* a, const ob::State* b) const override {
    const double* p = a->as<StateType>()->values;
    const double* q = b->as<StateType>()->values;
    double s = 0;
    for (unsigned i = 0; i < npos_; ++i) s += (p[i] - q[i]) * (p[i] - q[i]);
    return std::sqrt(s);
  }
  void interpolate(const ob::State* from, const ob::State* to, double t,
                   ob::State* out) const override {
    const double* p = from->as<StateType>()->values;
    const double* q = to->as<StateType>()->values;
    double* o = out->as<StateType>()->values;
    for (unsigned i = 0; i < npos_; ++i) o[i] = p[i] + t * (q[i] - p[i]);
    o[npos_] = kFree;
  }
  // An edge a -> b is not b -> a reversed: RRT* must check rewiring edges separately.
  bool hasSymmetricInterpolate() const override { return false; }
  unsigned npos() const { return npos_; }

 private:
  unsigned npos_;
};

// Samples from our own seeded stream (OMPL's global seed can be set once per process);
// goal bias lives here too so that RRTstar's own generator is never drawn from.
class SeededSampler : public ob::StateSampler {
 public:
  using Draw = std::function<void(ompl::RNG&, double*)>;
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed, Draw draw,
                std::vector<double> goal, double goal_bias, std::atomic<long>* count)
      : ob::StateSampler(space), draw_(std::move(draw)), goal_(std::move(goal)),
        goal_bias_(goal_bias), count_(count) {
    rng_.setLocalSeed(seed);
  }
  void sampleUniform(ob::State* s) override {
    double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    count_->fetch_add(1);
    if (rng_.uniform01() < goal_bias_)
      std::copy(goal_.begin(), goal_.end(), v);
    else
      draw_(rng_, v);
    v[goal_.size()] = kFree;
  }
  void sampleUniformNear(ob::State* s, const ob::State*, double) override { sampleUniform(s); }
  void sampleGaussian(ob::State* s, const ob::State*, double) override { sampleUniform(s); }

 private:
  Draw draw_;
  std::vector<double> goal_;
  double goal_bias_;
  std::atomic<long>* count_;
};

class PositionGoal : public ob::GoalRegion {
 public:
  PositionGoal(const ob::SpaceInformationPtr& si, std::vector<double> goal, double tol)
      : ob::GoalRegion(si), goal_(std::move(goal)) {
    setThreshold(tol);
  }
  double distanceGoal(const ob::State* st) const override {
    const double* v = st->as<ob::RealVectorStateSpace::StateType>()->values;
    double s = 0;
    for (std::size_t i = 0; i < goal_.size(); ++i) s += (v[i] - goal_[i]) * (v[i] - goal_[i]);
    return std::sqrt(s);
  }

 private:
  std::vector<double> goal_;
};

// The controller's motion along one edge: poses (npos positions + heading) at every step,
// and whether every step (and the pieces between steps) passed the checks.
struct EdgeMotion {
  std::vector<std::vector<double>> pose;
  bool ok = false;
};

using EdgeMotionFn = std::function<EdgeMotion(const double* from, const double* target)>;

class EdgeValidator : public ob::MotionValidator {
 public:
  EdgeValidator(const ob::SpaceInformationPtr& si, unsigned npos, EdgeMotionFn motion,
                double tol, double heading_tol)
      : ob::MotionValidator(si), npos_(npos), motion_(std::move(motion)), tol_(tol),
        heading_tol_(heading_tol) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const double* a = s1->as<ob::RealVectorStateSpace::StateType>()->values;
    const double* b = s2->as<ob::RealVectorStateSpace::StateType>()->values;
    if (std::abs(a[npos_]) > M_PI + 1e-9) return false;  // a tree state always has a heading
    const EdgeMotion r = motion_(a, b);
    if (!r.ok) {
      ++invalid_;
      return false;
    }
    const std::vector<double>& land = r.pose.back();
    if (std::abs(b[npos_]) > M_PI + 1e-9) {
      // A fresh sample: RRTstar copies it into the new node right after this call, so the
      // node becomes the landing state and its first edge is that motion exactly.
      double* w = const_cast<ob::State*>(s2)->as<ob::RealVectorStateSpace::StateType>()->values;
      std::copy(land.begin(), land.end(), w);
      ++valid_;
      return true;
    }
    double d2 = 0;
    for (unsigned i = 0; i < npos_; ++i) d2 += (land[i] - b[i]) * (land[i] - b[i]);
    const bool ok = std::sqrt(d2) <= tol_ && std::abs(wrap(land[npos_] - b[npos_])) <= heading_tol_;
    ok ? ++valid_ : ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const bool ok = checkMotion(s1, s2);
    if (!ok) {
      if (last_valid.first) si_->copyState(last_valid.first, s1);
      last_valid.second = 0.0;
    }
    return ok;
  }

 private:
  unsigned npos_;
  EdgeMotionFn motion_;
  double tol_, heading_tol_;
};

class PointChecker : public ob::StateValidityChecker {
 public:
  PointChecker(const ob::SpaceInformationPtr& si, std::function<bool(const double*)> ok)
      : ob::StateValidityChecker(si), ok_(std::move(ok)) {}
  bool isValid(const ob::State* s) const override {
    return ok_(s->as<ob::RealVectorStateSpace::StateType>()->values);
  }

 private:
  std::function<bool(const double*)> ok_;
};

struct StageResult {
  bool found = false;
  std::vector<std::vector<double>> dense;  // controller trajectory along the solution
  double length = 0, miss = 0;
  std::vector<double> history;  // best path length after each improvement
  long iterations = 0, nodes = 0;
  double runtime_s = 0;
};

using Clock = std::chrono::steady_clock;

// Grow one tree with OMPL's RRTstar and return the controller trajectory of its best path.
StageResult grow(unsigned npos, const std::vector<double>& lo, const std::vector<double>& hi,
                 const std::vector<double>& start, const std::vector<double>& goal,
                 const SeededSampler::Draw& draw, const EdgeMotionFn& motion,
                 const std::function<bool(const double*)>& point_ok, const RrtStarConfig& cfg,
                 std::uint32_t seed, double budget_s, Progress* progress) {
  const auto t0 = Clock::now();
  StageResult out;
  auto space = std::make_shared<PoseSpace>(npos);
  ob::RealVectorBounds b(npos + 1);
  for (unsigned i = 0; i < npos; ++i) b.setLow(i, lo[i]), b.setHigh(i, hi[i]);
  b.setLow(npos, -M_PI), b.setHigh(npos, M_PI);
  space->setBounds(b);
  std::atomic<long> samples{0};
  std::vector<double> goal_pos(goal.begin(), goal.begin() + npos);
  space->setStateSamplerAllocator([&, seed](const ob::StateSpace* sp) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(sp, seed, draw, goal_pos, cfg.goal_bias, &samples);
  });
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<PointChecker>(si, point_ok));
  si->setMotionValidator(std::make_shared<EdgeValidator>(si, npos, motion, cfg.land_tolerance,
                                                            cfg.land_heading_tolerance));
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> s(space);
  for (unsigned i = 0; i <= npos; ++i) s[i] = start[i];
  pdef->addStartState(s);
  pdef->setGoal(std::make_shared<PositionGoal>(si, goal_pos, cfg.goal_tolerance));
  auto obj = std::make_shared<ob::PathLengthOptimizationObjective>(si);
  obj->setCostThreshold(ob::Cost(0.0));  // never "good enough": use the whole budget
  pdef->setOptimizationObjective(obj);

  auto planner = std::make_shared<og::RRTstar>(si);
  planner->setRange(cfg.range);
  planner->setGoalBias(0.0);  // done by SeededSampler from the seeded stream
  // Linear search: exact and independent of any generator (GNAT picks pivots at random).
  planner->setNearestNeighbors<ompl::NearestNeighborsLinear>();
  planner->setProblemDefinition(pdef);
  planner->setup();

  ob::PlannerTerminationCondition ptc([&] {
    if (progress) progress->iteration.store(samples.load());
    // Polled by RRTstar once per sample, in its own thread: a cheap place to log its cost.
    const double best = planner->bestCost().value();
    if (std::isfinite(best) && (out.history.empty() || best < out.history.back()))
      out.history.push_back(best);
    const long n = samples.load();
    const bool reached = std::isfinite(best);
    return (n >= cfg.iterations && (reached || n >= cfg.max_iterations)) ||
           std::chrono::duration<double>(Clock::now() - t0).count() >= budget_s ||
           (progress && progress->cancel.load());
  });
  const ob::PlannerStatus st = planner->solve(ptc);
  out.iterations = samples.load();
  ob::PlannerData pd(si);
  planner->getPlannerData(pd);
  out.nodes = long(pd.numVertices());
  // An approximate solution (closest node, goal not reached) is no solution.
  if (st == ob::PlannerStatus::EXACT_SOLUTION && pdef->hasExactSolution()) {
    auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
    out.found = true;
    out.length = path->length();
    const auto& states = path->getStates();
    auto vals = [&](std::size_t k) {
      const double* v = states[k]->as<ob::RealVectorStateSpace::StateType>()->values;
      return std::vector<double>(v, v + npos + 1);
    };
    out.dense.push_back(vals(0));
    for (std::size_t k = 0; k + 1 < states.size(); ++k) {
      std::vector<double> to = vals(k + 1);
      // The end of the path is the goal itself, not the node near it.
      if (k + 2 == states.size()) std::copy(goal_pos.begin(), goal_pos.end(), to.begin());
      EdgeMotion r = motion(vals(k).data(), to.data());
      const std::size_t m = r.pose.size() - 1;
      // Spread the landing gap over the edge so the trajectory is continuous.
      for (std::size_t j = 1; j <= m; ++j) {
        std::vector<double> p = r.pose[j];
        const double f = double(j) / double(m);
        for (unsigned i = 0; i < npos; ++i) p[i] += f * (to[i] - r.pose[m][i]);
        out.dense.push_back(p);
      }
    }
    double miss = 0;
    for (unsigned i = 0; i < npos; ++i) miss += std::pow(states.back()->as<ob::RealVectorStateSpace::StateType>()->values[i] - goal_pos[i], 2);
    out.miss = std::sqrt(miss);
  } else {
    out.miss = pdef->getSolutionDifference();
  }
  out.runtime_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace

RrtStarPlanner::RrtStarPlanner(RrtStarConfig config) : config_(config) { config_.validate(); }

RrtStarOutput RrtStarPlanner::plan(const PlanRequest& req) const {
  const auto t0 = Clock::now();
  RrtStarOutput out;
  const RrtStarConfig& cfg = config_;
  if (!req.world) {
    out.status = Status::kInvalidInput;
    out.message = "PlanRequest.world is null";
    return out;
  }
  try {
    req.scenario.validate();
  } catch (const std::exception& e) {
    out.status = Status::kInvalidInput;
    out.message = e.what();
    return out;
  }
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  const World& W = *req.world;
  const Scenario& sc = req.scenario;
  const Limits& L = sc.limits;
  const Margins& M = req.margins;
  const int steps = cfg.steps_per_edge;
  const double h = cfg.dt, Te = steps * h;
  const double x0 = W.origin().x(), y0 = W.origin().y();
  const double x1 = x0 + (W.cols() - 1) * W.cell_size(), y1 = y0 + (W.rows() - 1) * W.cell_size();
  // Geometric checks keep the landing tolerance in reserve for the gaps spread over edges.
  const double slack = cfg.land_tolerance;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto remaining = [&] { return std::max(0.0, req.time_limit_s - elapsed()); };
  auto cancelled = [&] { return req.progress && req.progress->cancel.load(); };
  const std::uint32_t seed_ugv = std::uint32_t(cfg.seed * 2654435761u + 1u);

  // ---- Stage 1: the UGV on drivable cells with EDT >= clearance ----------------------
  const double kappa_ugv = std::min(std::tan(L.ugv_steer_max) / L.wheelbase_m,
                                    L.ugv_lat_acc_max / (cfg.ugv_speed * cfg.ugv_speed));
  const double steer_cap = std::atan(L.wheelbase_m * kappa_ugv);
  auto ugv_point_ok = [&](double x, double y) {
    return W.contains(x, y) && W.clearance(x, y) >= L.ugv_clearance_m + M.clearance + slack;
  };
  EdgeMotionFn ugv_motion = [&](const double* a, const double* tgt) {
    EdgeMotion r;
    r.pose.reserve(steps + 1);
    double x = a[0], y = a[1], th = a[2], v = std::min(cfg.ugv_speed, L.ugv_v_max), phi = 0.0;
    r.pose.push_back({x, y, th});
    for (int k = 0; k < steps; ++k) {
      const double dx = tgt[0] - x, dy = tgt[1] - y, d = std::hypot(dx, dy);
      // Speed that covers the remaining distance in the remaining time of the edge.
      const double v_cmd = std::min(d / (Te - k * h), std::min(cfg.ugv_speed, L.ugv_v_max));
      const double acc = std::clamp(cfg.k_speed * (v_cmd - v), -L.ugv_a_max, L.ugv_a_max);
      // Pure pursuit: the arc tangent to the heading through the target.
      const double alpha = d > 1e-9 ? wrap(std::atan2(dy, dx) - th) : 0.0;
      const double kappa = d > 1e-9 ? 2.0 * std::sin(alpha) / d : 0.0;
      const double phi_cmd = std::clamp(std::atan(L.wheelbase_m * kappa), -steer_cap, steer_cap);
      const double w = std::clamp(cfg.k_steer * (phi_cmd - phi), -L.ugv_steer_rate_max,
                                  L.ugv_steer_rate_max);
      const double xn = x + v * std::cos(th) * h, yn = y + v * std::sin(th) * h;
      th = wrap(th + v * std::tan(phi) / L.wheelbase_m * h);
      v = std::clamp(v + acc * h, 0.0, L.ugv_v_max);
      phi = std::clamp(phi + w * h, -steer_cap, steer_cap);
      // The step and the pieces between (at most 1 m apart).
      const int sub = std::max(1, int(std::ceil(std::hypot(xn - x, yn - y))));
      for (int j = 1; j <= sub; ++j) {
        const double f = double(j) / sub;
        if (!ugv_point_ok(x + f * (xn - x), y + f * (yn - y))) return r;
      }
      x = xn, y = yn;
      r.pose.push_back({x, y, th});
    }
    r.ok = true;
    return r;
  };
  // Samples: drivable cells with enough clearance, uniform within the cell.
  std::vector<Vec2> cells;
  for (Index rr = 0; rr < W.rows(); ++rr)
    for (Index cc = 0; cc < W.cols(); ++cc)
      if (W.edt()(rr, cc) >= L.ugv_clearance_m + M.clearance + slack)
        cells.emplace_back(x0 + cc * W.cell_size(), y0 + rr * W.cell_size());
  if (cells.empty()) {
    out.status = Status::kNoSolution;
    out.message = "stage 1 (UGV): no cell has the UGV clearance";
    return out;
  }
  SeededSampler::Draw ugv_draw = [&](ompl::RNG& rng, double* v) {
    const Vec2& c = cells[std::size_t(rng.uniformInt(0, int(cells.size()) - 1))];
    v[0] = c.x() + rng.uniformReal(-0.5, 0.5) * W.cell_size();
    v[1] = c.y() + rng.uniformReal(-0.5, 0.5) * W.cell_size();
  };
  const std::vector<double> ugv_start{sc.start_ugv.x(), sc.start_ugv.y(), wrap(sc.heading_ugv)};
  const std::vector<double> ugv_goal{sc.goal_ugv.x(), sc.goal_ugv.y()};
  StageResult s1 = grow(2, {x0, y0}, {x1, y1}, ugv_start, ugv_goal, ugv_draw, ugv_motion,
                        [&](const double* v) { return ugv_point_ok(v[0], v[1]); }, cfg,
                        seed_ugv, std::min(cfg.time_limit_s, remaining()), req.progress);
  out.ugv_iterations = s1.iterations, out.ugv_nodes = s1.nodes, out.ugv_runtime_s = s1.runtime_s;
  auto stop_status = [&]() {
    if (cancelled()) return Status::kInterrupted;
    return Status::kNoSolution;
  };
  // A stage that reached no goal ends the run: say which, and how close it came.
  const auto stage_failed = [&](const char* stage, const StageResult& r) {
    out.status = stop_status();
    std::ostringstream m;
    m << stage << ": no tree branch reached the goal in " << r.iterations << " samples ("
      << r.nodes << " nodes); closest " << r.miss << " m";
    out.message = m.str();
    out.runtime_s = elapsed();
    return out;
  };
  if (!s1.found) return stage_failed("stage 1 (UGV)", s1);
  out.ugv_length = s1.length;
  out.ugv_history = s1.history;
  out.ugv_path.resize(Index(s1.dense.size()), 2);
  for (std::size_t k = 0; k < s1.dense.size(); ++k)
    out.ugv_path(Index(k), 0) = s1.dense[k][0], out.ugv_path(Index(k), 1) = s1.dense[k][1];
  out.status = cancelled() ? Status::kInterrupted
                           : (s1.iterations < cfg.iterations ? Status::kTimeout : Status::kSolved);
  std::ostringstream m;
  m << "UGV tree " << s1.nodes << " nodes / " << s1.iterations << " samples, path " << s1.length << " m";
  out.message = m.str();
  out.runtime_s = elapsed();
  return out;
}

}  // namespace agplan::baselines
