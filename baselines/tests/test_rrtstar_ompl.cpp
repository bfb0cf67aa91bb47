// RRT* baseline on a small synthetic world: a flat open field with a wall across it.
#include "agplan_baselines/rrtstar.hpp"

#include <gtest/gtest.h>

namespace agplan {
namespace {

// 200 m x 200 m, 2 m cells, all drivable except a wall at x = 100 with a gap at the top;
// `closed` makes the wall reach the map edge (the goal is then unreachable for the UGV).
World wall_world(bool closed) {
  const int n = 100;
  GridD H = GridD::Zero(n, n);
  GridB drv = GridB::Constant(n, n, true);
  for (int r = 0; r < n; ++r)
    for (int c = 49; c <= 51; ++c)
      if (closed || r < 70) drv(r, c) = false, H(r, c) = 60.0;
  return World(H, drv, 2.0, Vec2(0, 0), {});
}

Scenario wall_scenario() {
  Scenario sc;
  sc.start_uav = Vec3(40, 40, 20);
  sc.start_ugv = Vec2(40, 40);
  sc.goal_uav = Vec3(160, 40, 20);
  sc.goal_ugv = Vec2(160, 40);
  sc.heading_uav = sc.heading_ugv = M_PI / 2;
  sc.N = 100;
  return sc;
}

baselines::RrtStarOutput run(const World& w, std::uint64_t seed, long iterations = 3000) {
  baselines::RrtStarConfig cfg;
  cfg.iterations = iterations;
  cfg.time_limit_s = 60;
  cfg.seed = seed;
  cfg.goal_tolerance = 10.0;  // the last edge is bent onto the goal
  PlanRequest req;
  req.world = &w;
  req.scenario = wall_scenario();
  return baselines::RrtStarPlanner(cfg).plan(req);
}

TEST(RrtStar, GoesAroundTheWallAndEveryPointHoldsTheClearance) {
  const World w = wall_world(false);
  const auto out = run(w, 1, 8000);
  ASSERT_TRUE(has_plan(out.status)) << out.message;
  ASSERT_GE(out.ugv_path.rows(), 2);
  const Index last = out.ugv_path.rows() - 1;
  EXPECT_NEAR((out.ugv_path.row(last).transpose() - Vec2(160, 40)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((out.ugv_path.row(0).transpose() - Vec2(40, 40)).norm(), 0.0, 1e-9);
  double top = 0;
  const Limits L;
  for (Index k = 0; k < out.ugv_path.rows(); ++k) {
    const double x = out.ugv_path(k, 0), y = out.ugv_path(k, 1);
    EXPECT_GE(w.clearance(x, y), L.ugv_clearance_m) << "UGV path point " << k;
    top = std::max(top, y);
    if (k) {
      EXPECT_LE((out.ugv_path.row(k) - out.ugv_path.row(k - 1)).norm(), 10.0 * 0.2 + 1.0);
    }
  }
  EXPECT_GT(top, 140.0);  // through the gap, over the wall's end
  EXPECT_GT(out.ugv_length, 2 * 70.0);  // round the wall: far longer than the 120 m line
  ASSERT_FALSE(out.ugv_history.empty());
  EXPECT_NEAR(out.ugv_history.back(), out.ugv_length, 1e-9);
}

TEST(RrtStar, UnreachableGoalIsNoSolution) {
  const World w = wall_world(true);
  const auto out = run(w, 1, 1500);
  EXPECT_EQ(out.status, Status::kNoSolution);
  EXPECT_EQ(out.ugv_path.rows(), 0);
  EXPECT_NE(out.message.find("stage 1"), std::string::npos) << out.message;
}

TEST(RrtStar, GrowsPastTheBudgetOnlyUntilTheFirstPathReachesTheGoal) {
  const World w = wall_world(false);
  baselines::RrtStarConfig cfg;
  cfg.iterations = 100;  // too few to get round the wall
  cfg.time_limit_s = 60;
  PlanRequest req;
  req.world = &w;
  req.scenario = wall_scenario();
  const auto cut = baselines::RrtStarPlanner(cfg).plan(req);
  ASSERT_EQ(cut.status, Status::kNoSolution) << cut.message;
  EXPECT_EQ(cut.ugv_iterations, 100);
  cfg.max_iterations = 20000;
  const auto on = baselines::RrtStarPlanner(cfg).plan(req);
  ASSERT_EQ(on.status, Status::kSolved) << on.message;
  EXPECT_GT(on.ugv_iterations, 100);
  EXPECT_LT(on.ugv_iterations, 20000);  // stopped at the first path, not at the cap
  EXPECT_EQ(on.ugv_history.size(), 1u);
  // A budget under which the tree reaches the goal is not changed by the cap.
  cfg.iterations = on.ugv_iterations + 500;
  const auto a = baselines::RrtStarPlanner(cfg).plan(req);
  cfg.max_iterations = 0;
  const auto b = baselines::RrtStarPlanner(cfg).plan(req);
  EXPECT_EQ(a.ugv_iterations, cfg.iterations);
  EXPECT_TRUE(a.ugv_path == b.ugv_path);
}

TEST(RrtStar, SameSeedSamePath) {
  const World w = wall_world(false);
  const auto a = run(w, 7, 1500), b = run(w, 7, 1500);
  ASSERT_EQ(a.status, b.status);
  ASSERT_GE(a.ugv_path.rows(), 2);
  EXPECT_TRUE(a.ugv_path == b.ugv_path);
  EXPECT_EQ(a.ugv_history, b.ugv_history);
}

TEST(RrtStar, ConfigValidateNamesTheField) {
  baselines::RrtStarConfig cfg;
  cfg.goal_bias = 1.5;
  try {
    cfg.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("goal_bias"), std::string::npos);
  }
}

}  // namespace
}  // namespace agplan
