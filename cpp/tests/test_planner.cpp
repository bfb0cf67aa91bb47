#include "agplan/planner.hpp"
#include "fixtures.hpp"

#include <gtest/gtest.h>

using namespace agplan;

namespace {
PlanRequest request(const World& w, int N = 60) {
  PlanRequest req;
  req.world = &w;
  req.scenario = test::valley_scenario(N);
  return req;
}
PsoConfig small(std::uint64_t seed, int threads) {
  PsoConfig c;
  c.particles = 70;
  c.iterations = 30;
  c.seed = seed;
  c.threads = threads;
  c.encoding = Encoding::kControls;  // the paper's per-step encoding; test_tracker.cpp has the other
  return c;
}
}  // namespace

TEST(SwarmPlanner, SameSeedSameResultOnOneAndTwoThreads) {
  const World w = test::valley_world();
  for (bool adaptive : {true, false}) {
    PsoConfig c1 = small(7, 1), c2 = small(7, 2);
    c1.adaptive_inertia = c2.adaptive_inertia = adaptive;
    const PlanOutput a = SwarmPlanner(c1).plan(request(w));
    const PlanOutput b = SwarmPlanner(c2).plan(request(w));
    ASSERT_EQ(a.status, Status::kSolved);
    EXPECT_EQ(a.history, b.history);
    EXPECT_TRUE(a.controls == b.controls);
  }
}

TEST(SwarmPlanner, BestCostNeverIncreases) {
  const World w = test::valley_world();
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    const PlanOutput o = SwarmPlanner(small(seed, 2)).plan(request(w));
    ASSERT_EQ(o.history.size(), 31u);
    for (std::size_t i = 1; i < o.history.size(); ++i) EXPECT_LE(o.history[i], o.history[i - 1]);
  }
}

TEST(SwarmPlanner, ZeroBudgetAndCancelReturnPromptlyWithStatus) {
  const World w = test::valley_world();
  PlanRequest req = request(w);
  req.time_limit_s = 0.0;
  const PlanOutput o = SwarmPlanner(small(1, 2)).plan(req);
  EXPECT_EQ(o.status, Status::kTimeout);
  EXPECT_EQ(o.iterations, 0);
  EXPECT_EQ(o.controls.rows(), 60);
  Progress prog;
  prog.cancel = true;
  req.time_limit_s = 1e9;
  req.progress = &prog;
  EXPECT_EQ(SwarmPlanner(small(1, 2)).plan(req).status, Status::kInterrupted);
}

TEST(SwarmPlanner, SeedsAreUsedAndInvalidInputIsAStatus) {
  const World w = test::valley_world();
  PlanRequest req = request(w);
  req.initial.push_back(MatrixRM::Zero(60, 5));  // standing still: no constraint violation
  const PlanOutput o = SwarmPlanner(small(3, 1)).plan(req);
  const Rollout still = simulate(w, req.scenario, MatrixRM::Zero(60, 5), req.margins);
  EXPECT_LE(o.history.front(), still.optimiser_terms.F * (1 + 1e-5));
  req.initial[0] = MatrixRM::Zero(59, 5);
  const PlanOutput bad = SwarmPlanner(small(3, 1)).plan(req);
  EXPECT_EQ(bad.status, Status::kInvalidInput);
  EXPECT_NE(bad.message.find("initial[0]"), std::string::npos);
  PsoConfig c = small(3, 1);
  c.particles = 1;
  EXPECT_EQ(SwarmPlanner(c).plan(request(w)).status, Status::kInvalidInput);
}
