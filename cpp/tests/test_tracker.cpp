// The tracker encoding on the valley world: a straight route along the road, the UAV's
// corridor pushed round the no-fly square.
#include "agplan/model.hpp"
#include "agplan/planner.hpp"
#include "fixtures.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace agplan {
namespace {

Route valley_route(const Scenario& sc) {
  Route r;
  r.ds = 1.0;
  const int M = int(sc.goal_ugv.x() - sc.start_ugv.x()) + 1;
  for (int k = 0; k < M; ++k) {
    const double x = sc.start_ugv.x() + k;
    r.x.push_back(x); r.y.push_back(60.0); r.tx.push_back(1.0); r.ty.push_back(0.0);
    r.v_limit.push_back(20.0); r.width_left.push_back(5.0); r.width_right.push_back(5.0);
    r.ground.push_back(0.0);
    // Past the square (x 180-200, y 50-70) on its north side, blended in and out.
    const double u = std::clamp(1.0 - std::abs(x - 190.0) / 70.0, 0.0, 1.0);
    const double t = std::min(1.0, 1.6 * u * u * (3 - 2 * u));
    r.uav_x.push_back(x); r.uav_y.push_back(60.0 + 25.0 * t);
    r.uav_ratio.push_back(1.0); r.uav_width_left.push_back(2.0); r.uav_width_right.push_back(2.0);
  }
  for (std::size_t k = 0; k < r.x.size(); ++k) {
    const std::size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, r.x.size() - 1);
    const double dx = r.uav_x[b] - r.uav_x[a], dy = r.uav_y[b] - r.uav_y[a];
    const double n = std::hypot(dx, dy);
    r.uav_tx.push_back(dx / n); r.uav_ty.push_back(dy / n);
  }
  return r;
}

TEST(Tracker, ArrivesExactlyAndItsControlsReproduceItsStates) {
  const World w = test::valley_world();
  Scenario sc = test::valley_scenario(200);
  const Route route = valley_route(sc);
  TrackerConfig cfg;
  MatrixRM kn = MatrixRM::Zero(cfg.knots, kTrackerChannels);
  kn.col(kUgvSpeed).setConstant(1.0);
  kn.col(kUavHeight).setConstant(20.0);
  const Rollout r = simulate_tracker(w, sc, route, cfg, kn);
  EXPECT_LT(r.terms.punish_ugv, 1e-3);   // 1e7 per metre: under 0.1 micrometre
  EXPECT_LT(r.terms.punish_uav, 1e-3);
  for (const auto& [code, v] : r.excess) EXPECT_EQ(v, 0.0) << code;
  const Rollout again = simulate(w, sc, r.controls);
  EXPECT_EQ((again.uav - r.uav).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((again.ugv - r.ugv).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Tracker, SwarmOnKnotsFallsAndNeedsTheRoute) {
  const World w = test::valley_world();
  Scenario sc = test::valley_scenario(200);
  const Route route = valley_route(sc);
  PsoConfig cfg;
  cfg.particles = 40;
  cfg.iterations = 30;
  cfg.seed = 7;
  PlanRequest req;
  req.world = &w;
  req.scenario = sc;
  SwarmPlanner planner(cfg);
  PlanOutput none = planner.plan(req);
  EXPECT_EQ(none.status, Status::kInvalidInput);
  EXPECT_NE(none.message.find("route"), std::string::npos);
  req.route = &route;
  const PlanOutput out = planner.plan(req);
  ASSERT_EQ(out.status, Status::kSolved) << out.message;
  EXPECT_LT(out.history.back(), out.history.front());
  for (std::size_t i = 1; i < out.history.size(); ++i) EXPECT_LE(out.history[i], out.history[i - 1]);
  EXPECT_EQ(out.knots.rows(), cfg.tracker.knots);
}

}  // namespace
}  // namespace agplan
