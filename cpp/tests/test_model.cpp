#include "agplan/model.hpp"
#include "fixtures.hpp"

#include <gtest/gtest.h>

using namespace agplan;

TEST(Simulate, StatesStayInsideTheirBoundsOnRandomControls) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(120);
  const Limits& L = sc.limits;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const Rollout r = simulate(w, sc, test::random_controls(sc.N, seed));
    ASSERT_TRUE(r.uav.allFinite() && r.ugv.allFinite());
    for (int i = 0; i <= sc.N; ++i) {
      EXPECT_GE(r.uav(i, 3), -1e-12);
      EXPECT_LE(r.uav(i, 3), L.uav_v_max + 1e-9);
      EXPECT_LE(std::abs(r.uav(i, 5)), L.uav_pitch_max + 1e-9);
      EXPECT_GE(r.ugv(i, 2), -1e-12);
      EXPECT_LE(std::abs(r.ugv(i, 4)), L.ugv_steer_max + 1e-9);
    }
    for (int i = 0; i < sc.N; ++i) {  // states are the integral of the effective controls
      EXPECT_NEAR(r.uav(i + 1, 3) - r.uav(i, 3), r.controls(i, 0) * sc.dt, 1e-9);
      EXPECT_NEAR(r.ugv(i + 1, 4) - r.ugv(i, 4), r.controls(i, 4) * sc.dt, 1e-9);
      EXPECT_LE(std::abs(r.controls(i, 0)), L.uav_a_max + 1e-9);
    }
    EXPECT_GE(r.terms.F, r.terms.punish_uav + r.terms.punish_ugv);
  }
}

TEST(Simulate, FloatKernelAgreesWithExactPath) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(100);
  const int n = 70;  // not a multiple of the block: exercises the padding
  MatrixRM all(n * sc.N, 5);
  for (int p = 0; p < n; ++p) all.block(p * sc.N, 0, sc.N, 5) = test::random_controls(sc.N, 100 + p) * 0.3;
  const auto fast = evaluate_fast(w, sc, all, Margins{});
  for (int p = 0; p < n; ++p) {
    const Rollout r = simulate(w, sc, all.block(p * sc.N, 0, sc.N, 5), Margins{});
    EXPECT_NEAR(fast[p], r.terms.F, 2e-3 * std::abs(r.terms.F) + 1e-3) << "particle " << p;
  }
}

TEST(Simulate, RejectsWrongShape) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(10);
  EXPECT_THROW(simulate(w, sc, MatrixRM::Zero(9, 5)), std::invalid_argument);
}
