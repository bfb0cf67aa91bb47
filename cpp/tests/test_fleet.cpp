// The fleet's joint objective in the core (agplan/fleet.hpp) on the valley world: two
// pairs meeting head-on on its road, and the one-pair fleet that must be the pair itself.
#include "agplan/fleet.hpp"
#include "agplan/model.hpp"
#include "fixtures.hpp"
#include "fleet_impl.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace agplan {
namespace {

Scenario westbound(int N) {
  Scenario sc = test::valley_scenario(N);
  std::swap(sc.start_uav, sc.goal_uav);
  std::swap(sc.start_ugv, sc.goal_ugv);
  sc.heading_uav = sc.heading_ugv = M_PI;
  return sc;
}

PsoConfig small(std::uint64_t seed, int threads) {
  PsoConfig c;
  c.particles = 40;
  c.iterations = 12;
  c.seed = seed;
  c.threads = threads;
  return c;
}

// Two pairs head-on on the valley road: east from x = 20, west from x = 300.
struct HeadOn {
  World w = test::valley_world();
  Scenario east = test::valley_scenario(220), west = westbound(220);
  Route re = test::valley_route(east), rw = test::valley_route(west);
  FleetRequest req;
  explicit HeadOn(int delay = 0) {
    req.world = &w;
    req.pairs = {FleetPair{east, &re, TrackerConfig{}, 0}, FleetPair{west, &rw, TrackerConfig{}, delay}};
    req.ugv_separation_m = 6.0;
    req.swarm = small(5, 2);
  }
  // Knots at random inside each pair's box, seeded.
  MatrixRM knots(std::uint64_t seed) const {
    std::mt19937_64 gen(seed);
    const int K = TrackerConfig{}.knots;
    MatrixRM a(K, 10);
    for (int k = 0; k < 2; ++k) {
      const TrackerBox b = tracker_box(TrackerConfig{}, req.pairs[k].scenario.limits, req.margins);
      for (int c = 0; c < 5; ++c) {
        // Speeds near the route's limit and heights mid-band: rollouts that arrive.
        const double mid = c == kUgvSpeed ? 0.9 : c == kUavHeight ? 22.0 : 0.0;
        const double half = c == kUgvSpeed ? 0.2 : 0.3 * (b.hi[c] - b.lo[c]) / 2;
        std::uniform_real_distribution<double> u(mid - half, mid + half);
        for (int j = 0; j < K; ++j) a(j, 5 * k + c) = std::clamp(u(gen), b.lo[c], b.hi[c]);
      }
    }
    return a;
  }
};

TEST(FleetSwarm, OnePairFleetIsThePairsOwnSwarmToTheBit) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(200);
  const Route route = test::valley_route(sc);
  const PsoConfig cfg = small(3, 2);
  PlanRequest one;
  one.world = &w;
  one.scenario = sc;
  one.route = &route;
  const PlanOutput pair = SwarmPlanner(cfg).plan(one);
  ASSERT_EQ(pair.status, Status::kSolved) << pair.message;

  FleetRequest req;
  req.world = &w;
  req.pairs = {FleetPair{sc, &route, cfg.tracker, 0}};
  req.swarm = cfg;
  const FleetPlanOutput fleet = FleetSwarmPlanner().plan(req);
  ASSERT_EQ(fleet.status, Status::kSolved) << fleet.message;
  // The float costs steered both swarms alike (or their knots would part), and the exact
  // incumbent's cost is the pair's in every iteration.
  EXPECT_TRUE(fleet.knots == pair.knots);
  EXPECT_EQ(fleet.history, pair.history);
  EXPECT_EQ(fleet.best_cost, pair.best_cost);
  const Rollout r = simulate_tracker(w, sc, route, cfg.tracker, pair.knots);
  EXPECT_EQ(fleet.pair_terms[0].F, r.terms.F);
  EXPECT_TRUE(fleet.controls[0] == r.controls);
  const Rollout opt = simulate_tracker(w, sc, route, cfg.tracker, pair.knots, req.margins, false);
  EXPECT_EQ(evaluate_fleet(req, pair.knots, false).F, opt.terms.F);
  EXPECT_EQ(fleet.reported.total(), 0.0);
}

TEST(FleetSwarm, ClosestApproachAgainstBruteForce) {
  std::mt19937_64 gen(17);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  int close = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int dims = 2 + trial % 2;
    double a0[3], a1[3], b0[3], b1[3];
    for (int c = 0; c < 3; ++c) {
      a0[c] = u(gen); b0[c] = a0[c] + 0.5 * u(gen);
      a1[c] = a0[c] + 0.5 * u(gen); b1[c] = b0[c] + 0.5 * u(gen);
    }
    double brute = 1e300;
    for (int i = 0; i <= 20000; ++i) {
      const double s = i / 20000.0;
      double d2 = 0;
      for (int c = 0; c < dims; ++c) {
        const double e = (a0[c] + s * (a1[c] - a0[c])) - (b0[c] + s * (b1[c] - b0[c]));
        d2 += e * e;
      }
      brute = std::min(brute, std::sqrt(d2));
    }
    const double exact = detail::closest_approach<double>(a0, a1, b0, b1, dims);
    EXPECT_LE(exact, brute + 1e-12);
    EXPECT_GE(exact, brute - 1e-5);
    float fa0[3], fa1[3], fb0[3], fb1[3];
    for (int c = 0; c < 3; ++c) fa0[c] = float(a0[c]), fa1[c] = float(a1[c]), fb0[c] = float(b0[c]), fb1[c] = float(b1[c]);
    EXPECT_NEAR(detail::closest_approach<float>(fa0, fa1, fb0, fb1, dims), exact, 1e-4);
    close += exact < brute - 1e-9;  // strictly between samples: not just the ends
  }
  EXPECT_GT(close, 100);
}

// The exact fleet evaluation's metres against a recomputation from its pairs' states
// alone: separation by dense sampling of every step, links and the cut tail at the states.
TEST(FleetSwarm, MetresAreWhatTheStatesShow) {
  HeadOn h(150);  // a wait that cuts the west pair's motion short
  h.req.links = {FleetLink{0, 3, 60.0}};  // the east UAV to the west UGV
  h.req.uav_separation_m = 12.0;
  int charged = 0, cut = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const MatrixRM kn = h.knots(seed);
    for (const bool judged : {true, false}) {
      const FleetEvaluation e = evaluate_fleet(h.req, kn, judged);
      const double margin = judged ? 0.0 : h.req.separation_margin_m;
      const int N = h.east.N, d = h.req.pairs[1].delay;
      auto pos = [&](int v, int t) {
        const Rollout& r = e.pairs[std::size_t(v / 2)];
        const int j = std::max(0, t - (v / 2 == 1 ? d : 0));
        if (v % 2 == 0) return Vec3(r.uav(j, 0), r.uav(j, 1), r.uav(j, 2));
        return Vec3(r.ugv(j, 0), r.ugv(j, 1), h.w.height(r.ugv(j, 0), r.ugv(j, 1)));
      };
      double sep = 0, link = 0, slack = 0;
      for (int t = 0; t < N; ++t) {
        for (int kind = 0; kind < 2; ++kind) {
          const double least = (kind == 0 ? h.req.uav_separation_m : h.req.ugv_separation_m) + margin;
          double dmin = 1e300;
          for (int i = 0; i <= 400; ++i) {
            const double s = i / 400.0;
            Vec3 r = (1 - s) * (pos(kind, t) - pos(kind + 2, t)) + s * (pos(kind, t + 1) - pos(kind + 2, t + 1));
            if (kind == 1) r.z() = 0;
            dmin = std::min(dmin, r.norm());
          }
          sep += std::max(0.0, least - dmin);
        }
      }
      const double lmax = 60.0 - (judged ? 0.0 : h.req.link_margin_m);
      for (int t = 0; t <= N; ++t) link += std::max(0.0, (pos(0, t) - pos(3, t)).norm() - lmax);
      const Rollout& w = e.pairs[1];
      for (int j = N - d; j < N; ++j) {
        slack += (w.uav.row(j).head(3) - w.uav.row(N).head(3)).norm();
        slack += (w.ugv.row(j).head(2) - w.ugv.row(N).head(2)).norm();
      }
      EXPECT_NEAR(e.metres.separation, sep, 1e-3 + 1e-4 * sep) << seed;
      EXPECT_NEAR(e.metres.links, link, 1e-9 + 1e-12 * link) << seed;
      EXPECT_NEAR(e.metres.slack, slack, 1e-9 + 1e-12 * slack) << seed;
      double F = 0;
      for (const Rollout& r : e.pairs) F += r.terms.F;
      EXPECT_EQ(e.F, F + h.req.penalty_weight * e.metres.total());
      charged += e.metres.separation > 0;
      cut += e.metres.slack > 0;
    }
  }
  EXPECT_GT(charged, 0);  // the random plans do meet
  EXPECT_GT(cut, 0);
}

// The swarm's float cost (traced passes) approximates the exact one with margins.
TEST(FleetSwarm, FloatCostFollowsTheExactOne) {
  HeadOn h(4);
  MatrixRM all(3 * TrackerConfig{}.knots, 10);
  for (int s = 0; s < 3; ++s) all.middleRows(s * TrackerConfig{}.knots, TrackerConfig{}.knots) = h.knots(10 + s);
  const std::vector<double> fast = evaluate_fleet_fast(h.req, all);
  ASSERT_EQ(fast.size(), 3u);
  for (int s = 0; s < 3; ++s) {
    const FleetEvaluation e = evaluate_fleet(h.req, h.knots(10 + s), false);
    EXPECT_NEAR(fast[std::size_t(s)], e.F, 1e-3 * e.F + 50.0) << s;
  }
}

TEST(FleetSwarm, SameSeedSameResultOnOneAndTwoThreadsAndThePairsPass) {
  HeadOn h;
  h.req.initial = {h.knots(2)};
  h.req.jitter = 0.1;
  FleetRequest one = h.req;
  one.swarm.threads = 1;
  const FleetPlanOutput a = FleetSwarmPlanner().plan(h.req), b = FleetSwarmPlanner().plan(one);
  ASSERT_EQ(a.status, Status::kSolved) << a.message;
  EXPECT_EQ(a.history, b.history);
  EXPECT_TRUE(a.knots == b.knots);
  EXPECT_EQ(a.best_cost, b.best_cost);
  ASSERT_EQ(a.controls.size(), 2u);
  for (std::size_t i = 1; i < a.history.size(); ++i) EXPECT_LE(a.history[i], a.history[i - 1]);
  EXPECT_GT(a.start_metres.separation, 0.0);     // the seed's pass is too close
  EXPECT_LT(a.metres.total(), a.start_metres.total());
}

TEST(FleetSwarm, BadInputIsAStatusNamingTheField) {
  HeadOn h;
  h.req.pairs[1].delay = 500;
  FleetPlanOutput o = FleetSwarmPlanner().plan(h.req);
  EXPECT_EQ(o.status, Status::kInvalidInput);
  EXPECT_NE(o.message.find("pairs[1].delay"), std::string::npos) << o.message;
  h.req.pairs[1].delay = 0;
  h.req.links = {FleetLink{0, 4, 50.0}};
  o = FleetSwarmPlanner().plan(h.req);
  EXPECT_NE(o.message.find("links[0].b"), std::string::npos) << o.message;
  h.req.links.clear();
  h.req.initial = {MatrixRM::Zero(16, 5)};
  o = FleetSwarmPlanner().plan(h.req);
  EXPECT_NE(o.message.find("initial[0]"), std::string::npos) << o.message;
  h.req.initial.clear();
  h.req.pairs[1].route = nullptr;
  o = FleetSwarmPlanner().plan(h.req);
  EXPECT_NE(o.message.find("pairs[1]: route"), std::string::npos) << o.message;
}

TEST(FleetSwarm, CancelAndTimeLimitEndTheSearch) {
  HeadOn h;
  Progress prog;
  prog.cancel.store(true);
  h.req.progress = &prog;
  const FleetPlanOutput o = FleetSwarmPlanner().plan(h.req);
  EXPECT_EQ(o.status, Status::kInterrupted);
  EXPECT_EQ(o.iterations, 0);
  EXPECT_EQ(o.knots.cols(), 10);
  h.req.progress = nullptr;
  h.req.time_limit_s = 0.0;
  EXPECT_EQ(FleetSwarmPlanner().plan(h.req).status, Status::kTimeout);
}

}  // namespace
}  // namespace agplan
