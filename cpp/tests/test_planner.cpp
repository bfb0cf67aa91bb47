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

TEST(SwarmPlanner, SwarmTermsAreThePersonalBestsReportedTerms) {
  const World w = test::valley_world();
  PlanRequest req = request(w);
  // A swarm that cannot move (no inertia, no pulls): the personal bests stay the seeds,
  // so each row must be the seed's reported terms, exactly.
  for (double a : {0.0, 0.5, 1.0}) req.initial.push_back(MatrixRM::Constant(60, 5, a));
  PsoConfig c = small(5, 2);
  c.particles = 3;
  c.iterations = 2;
  c.adaptive_inertia = false;
  c.w_fixed = c.c1 = c.c2 = 0.0;
  const PlanOutput off = SwarmPlanner(c).plan(req);
  EXPECT_EQ(off.swarm_terms.size(), 0);
  c.swarm_terms = true;
  const PlanOutput on = SwarmPlanner(c).plan(req);
  ASSERT_EQ(on.status, Status::kSolved);
  EXPECT_EQ(on.history, off.history);  // asking for the terms does not change the run
  ASSERT_EQ(on.swarm_terms.rows(), 3);
  ASSERT_EQ(on.swarm_terms.cols(), Index(kTermFields.size()));
  double best = std::numeric_limits<double>::infinity();
  for (int j = 0; j < 3; ++j) {
    const Terms t = simulate(w, req.scenario, req.initial[std::size_t(j)]).terms;
    for (std::size_t k = 0; k < kTermFields.size(); ++k)
      EXPECT_EQ(on.swarm_terms(j, Index(k)), t.*kTermFields[k].value) << j << " " << kTermFields[k].key;
    best = std::min(best, t.F);
  }
  EXPECT_EQ(on.best_cost, best);
}
