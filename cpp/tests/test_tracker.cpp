// The tracker encoding on the valley world: a straight route along the road, the UAV's
// corridor pushed round the no-fly square.
#include "agplan/model.hpp"
#include "agplan/planner.hpp"
#include "fixtures.hpp"
#include "kernel_fast.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace agplan {
namespace {

using test::valley_route;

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

// A route along the valley that snakes +-8 m about its axis every 60 m (radius about 11 m):
// slow plans follow it, fast ones run off the road and are stopped as lost.
Route wavy_route(const Scenario& sc) {
  Route r = valley_route(sc);
  const double k = 2 * M_PI / 60.0;
  for (std::size_t j = 0; j < r.x.size(); ++j) {
    const double u = r.x[j] - sc.start_ugv.x();
    const double fade = std::min({1.0, u / 30.0, (sc.goal_ugv.x() - r.x[j]) / 30.0});
    r.y[j] = 60.0 + 8.0 * fade * std::sin(k * u);
  }
  for (std::size_t j = 0; j < r.x.size(); ++j) {
    const std::size_t a = j == 0 ? 0 : j - 1, b = std::min(j + 1, r.x.size() - 1);
    const double dx = r.x[b] - r.x[a], dy = r.y[b] - r.y[a], n = std::hypot(dx, dy);
    r.tx[j] = dx / n; r.ty[j] = dy / n;
  }
  return r;
}

// The swarm's rollouts finish a plan once it stands still and run in passes, regrouped
// after each among the plans still moving (kernel_fast.hpp). Against rollouts that
// integrate every step: the same terms; and a rollout stopped and resumed in other blocks,
// next to other plans, gives exactly what one straight through gives.
TEST(Tracker, EarlyFinishAndResumedRolloutsMatchFullRollouts) {
  using detail::kBlock;
  const World w = test::valley_world();
  Scenario sc = test::valley_scenario(300);
  TrackerConfig cfg;
  const Margins mg;
  const auto m = detail::make_params<float>(w, sc, mg, w.elevation_f().data(), w.edt_f().data(),
                                            w.sdf_f().data());
  const TrackerBox box = tracker_box(cfg, sc.limits, mg);
  const auto& K = detail::fast_kernels();
  const std::size_t n = 3 * kBlock, D = std::size_t(cfg.knots) * kTrackerChannels;
  const std::size_t N = std::size_t(sc.N);
  for (const bool wavy : {false, true}) {
    SCOPED_TRACE(wavy ? "wavy route" : "straight route");
    const Route route = wavy ? wavy_route(sc) : valley_route(sc);
    const auto data = detail::make_tracker<float>(route, cfg, sc, m);
    std::vector<float> X(D * n);
    detail::SwarmView s;
    s.X = X.data(); s.D = D; s.ld = n; s.knots = cfg.knots;
    std::mt19937 gen(wavy ? 12 : 11);
    for (std::size_t p = 0; p < n; ++p)
      for (std::size_t d = 0; d < D; ++d) {
        const int c = s.channel(d);
        // Speeds from 0.2 to 1.4 times the route's 20 m/s, lines near the centreline.
        const double mid = c == kUgvSpeed ? 0.8 : c == kUavHeight ? 20.0 : 0.0;
        const double half = c == kUgvSpeed ? 0.6 : 0.15 * (box.hi[c] - box.lo[c]);
        const double u = std::uniform_real_distribution<double>(-half, half)(gen);
        X[s.at(d, p)] = float(std::clamp(mid + u, box.lo[c], box.hi[c]));
      }
    std::vector<float> full(detail::kNumTerms * n), straight(detail::kNumTerms * n);
    for (std::size_t p0 = 0; p0 < n; p0 += kBlock) {
      float t1[detail::kNumTerms * kBlock], t2[detail::kNumTerms * kBlock];
      K.evaluate_tracker(m, data.params, X.data() + s.block(p0), t1, false);
      K.evaluate_tracker(m, data.params, X.data() + s.block(p0), t2, true);
      for (int k = 0; k < detail::kNumTerms; ++k)
        for (int p = 0; p < kBlock; ++p) {
          full[k * n + p0 + p] = t1[k * kBlock + p];
          straight[k * n + p0 + p] = t2[k * kBlock + p];
        }
    }
    std::vector<float> comps(std::size_t(detail::LaneStore::kComps) * n);
    std::vector<float> terms(std::size_t(detail::kNumTerms) * n);
    std::vector<std::uint8_t> done(n, 0);
    detail::LaneStore store{comps.data(), terms.data(), done.data(), n};
    // Short passes, each regrouping in reverse order: lanes change block and position.
    const int pass = 16;
    std::vector<std::uint32_t> active(n);
    for (std::size_t p = 0; p < n; ++p) active[p] = std::uint32_t(p);
    for (int i0 = 0; i0 < sc.N; i0 += pass) {
      for (std::size_t a0 = 0; a0 < active.size(); a0 += kBlock) {
        const int count = int(std::min<std::size_t>(kBlock, active.size() - a0));
        K.tracker_pass(m, data.params, s, store, active.data() + a0, count, i0,
                       std::min(sc.N, i0 + pass));
      }
      std::vector<std::uint32_t> next;
      for (auto it = active.rbegin(); it != active.rend(); ++it)
        if (!done[*it]) next.push_back(*it);
      active.swap(next);
    }
    int stopped = 0, lost = 0;
    for (std::size_t p = 0; p < n; ++p) {
      ASSERT_TRUE(done[p]) << p;
      for (int k = 0; k < detail::kNumTerms; ++k) {
        if (k == detail::kSettled) continue;
        // Compiled apart (and with -ffast-math, so a lane may round differently next to
        // other lanes, see TrackerControls::step): float rounding lands a plan on its goal
        // within about 1e-6 m either way (10 in the terminal terms, 1e7 per metre), and a
        // plan driving off the road amplifies it to a few 1e-4 of its sums. One step more
        // or less of a plan at rest would be about 1 % of its sums.
        const bool terminal = k == detail::kPunUav || k == detail::kPunUgv || k == detail::kF;
        const float ref = full[k * n + p], tol = 1e-3f * std::abs(ref) + (terminal ? 20.0f : 1e-6f);
        EXPECT_NEAR(straight[k * n + p], ref, tol) << "term " << k << " lane " << p;
        EXPECT_NEAR(terms[k * n + p], ref, tol) << "term " << k << " lane " << p;
      }
      const bool early = straight[detail::kSettled * n + p] < float(N);
      stopped += early;
      // Stopped far from the goal (the terminal weight is 1e7 per metre): lost.
      lost += early && straight[detail::kPunUgv * n + p] > 1e8f;
    }
    // Both shortcuts must actually be exercised.
    EXPECT_GT(stopped, int(n) / 3);
    if (wavy) {
      EXPECT_GT(lost, int(n) / 4);
    }
  }
}

// A route that leaves the drivable band: the UGV follows it off the road until its
// clearance drops below lost_clearance, then both vehicles stop and stay stopped.
TEST(Tracker, ARouteOffTheRoadStopsBothVehicles) {
  const World w = test::valley_world();
  Scenario sc = test::valley_scenario(200);
  Route route = valley_route(sc);
  for (std::size_t k = 0; k < route.x.size(); ++k) {
    // From x = 80 on, climb north at 0.3 m per metre: out of the band (|y - 60| <= 12).
    const double dx = std::max(0.0, route.x[k] - 80.0);
    route.y[k] = 60.0 + 0.3 * dx;
    const double n = std::hypot(1.0, dx > 0 ? 0.3 : 0.0);
    route.tx[k] = 1.0 / n; route.ty[k] = (dx > 0 ? 0.3 : 0.0) / n;
  }
  TrackerConfig cfg;
  MatrixRM kn = MatrixRM::Zero(cfg.knots, kTrackerChannels);
  kn.col(kUgvSpeed).setConstant(1.0);
  kn.col(kUavHeight).setConstant(20.0);
  const Rollout r = simulate_tracker(w, sc, route, cfg, kn);
  const Index last = r.ugv.rows() - 1;
  EXPECT_EQ(r.ugv(last, 2), 0.0);   // UGV speed
  EXPECT_EQ(r.uav(last, 3), 0.0);   // UAV speed
  EXPECT_LT(w.clearance(r.ugv(last, 0), r.ugv(last, 1)), 5.0);
  EXPECT_GT(r.terms.punish_ugv, 1e8);  // far from its goal
  // It stops where it has just lost the road, not further on.
  EXPECT_LT(r.ugv(last, 1), 60.0 + 12.0 + 10.0);
  // Once stopped, it stays: the last 20 states are one.
  for (Index i = last - 20; i < last; ++i) {
    EXPECT_EQ((r.ugv.row(i) - r.ugv.row(last)).cwiseAbs().maxCoeff(), 0.0) << i;
    EXPECT_EQ((r.uav.row(i) - r.uav.row(last)).cwiseAbs().maxCoeff(), 0.0) << i;
  }
  cfg.lost_clearance = 0.0;  // never lost: it drives on up the slope
  const Rollout on = simulate_tracker(w, sc, route, cfg, kn);
  EXPECT_GT(on.ugv(on.ugv.rows() - 1, 1), r.ugv(last, 1) + 10.0);
  // A plan that keeps to its road is not touched by the law.
  const Route road = valley_route(sc);
  const Rollout plain = simulate_tracker(w, sc, road, cfg, kn);
  cfg.lost_clearance = TrackerConfig{}.lost_clearance;
  const Rollout law = simulate_tracker(w, sc, road, cfg, kn);
  EXPECT_EQ((plain.ugv - law.ugv).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((plain.uav - law.uav).cwiseAbs().maxCoeff(), 0.0);
  cfg.lost_clearance = -1.0;
  EXPECT_THROW(cfg.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace agplan
