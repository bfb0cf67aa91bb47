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
    EXPECT_NEAR(fast[p], r.optimiser_terms.F, 2e-3 * std::abs(r.optimiser_terms.F) + 1e-3)
        << "particle " << p;
  }
}

TEST(Simulate, RejectsWrongShape) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(10);
  EXPECT_THROW(simulate(w, sc, MatrixRM::Zero(9, 5)), std::invalid_argument);
}

namespace {
double excess_of(const Excess& e, const std::string& code) {
  for (const auto& [c, v] : e)
    if (c == code) return v;
  ADD_FAILURE() << "no check named " << code;
  return 0;
}
}  // namespace

TEST(EvaluateStates, GivesSimulatesTermsOnItsStates) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(90);
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const Rollout r = simulate(w, sc, test::random_controls(sc.N, 300 + seed) * 0.4);
    const StateEvaluation e = evaluate_states(w, sc, r.uav, r.ugv);
    EXPECT_LT((e.controls - r.controls).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((e.roll_rate - r.roll_rate).cwiseAbs().maxCoeff(), 1e-9);
    const double pairs[][2] = {{e.terms.F, r.terms.F}, {e.terms.F_UAV_E, r.terms.F_UAV_E},
                               {e.terms.F_UGV_E, r.terms.F_UGV_E},
                               {e.terms.punish_constraints, r.terms.punish_constraints}};
    for (const auto& p : pairs) EXPECT_NEAR(p[0], p[1], 1e-9 * std::abs(p[1]) + 1e-9);
    // Only the penalty differs between the reported and the optimiser's terms.
    EXPECT_NEAR(r.terms.F_UAV_H, r.optimiser_terms.F_UAV_H, 1e-9 * r.terms.F_UAV_H);
    EXPECT_NEAR(r.terms.punish_uav, r.optimiser_terms.punish_uav, 1e-6);
  }
}

// Hovering next to the no-fly square (x from 180 m): the exact polygon decides, not the
// 2 m distance grid, which reads negative up to about a metre outside.
TEST(Judge, NoFlyIsMeasuredAgainstThePolygon) {
  const World w = test::valley_world();
  Scenario sc = test::valley_scenario(10);
  sc.start_uav = Vec3(179.5, 60, 20);
  sc.start_ugv = Vec2(179.5, 60);
  const Rollout out = simulate(w, sc, MatrixRM::Zero(sc.N, 5));
  EXPECT_EQ(out.terms.punish_constraints, 0.0);
  EXPECT_GT(out.optimiser_terms.punish_constraints, 0.0);  // the grid's view
  sc.start_uav.x() = sc.start_ugv.x() = 180.5;
  const Rollout in = simulate(w, sc, MatrixRM::Zero(sc.N, 5));
  EXPECT_NEAR(excess_of(in.excess, "nofly"), (sc.N + 1) * (0.5 - 1e-6), 1e-9);
  EXPECT_NEAR(in.terms.punish_constraints, sc.penalty_weight * (sc.N + 1) * (0.5 - 1e-6), 1e-3);
}

// A parked UGV whose speed and heading carry rounding noise is not turning on the spot.
TEST(Judge, ParkedVehicleIsNotACurvature) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(20);
  Rollout r = simulate(w, sc, MatrixRM::Zero(sc.N, 5));
  for (int i = 0; i <= sc.N; ++i) {
    r.ugv(i, 2) = i > 0 ? 1e-15 : 0.0;
    r.ugv(i, 3) = sc.heading_ugv + (i % 2) * 4.4e-16;
  }
  const StateEvaluation e = evaluate_states(w, sc, r.uav, r.ugv);
  EXPECT_EQ(e.terms.punish_constraints, 0.0);
  // Turning it on the spot is caught, by Eq. (2)'s heading consistency.
  r.ugv(10, 3) += 0.3;
  const StateEvaluation turned = evaluate_states(w, sc, r.uav, r.ugv);
  EXPECT_EQ(excess_of(turned.excess, "ugv_curvature"), 0.0);
  EXPECT_GT(excess_of(turned.excess, "ugv_heading_consistency"), 0.29);
}

// The start state includes both headings, wrapped: the same as the verifier's check.
TEST(Judge, StartHeadingsAreTheScenarios) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(10);
  Rollout r = simulate(w, sc, MatrixRM::Zero(sc.N, 5));
  EXPECT_EQ(excess_of(evaluate_states(w, sc, r.uav, r.ugv).excess, "start_state"), 0.0);
  for (int col : {-6, 3}) {   // UAV yaw (column 6 of uav), UGV heading (column 3 of ugv)
    Rollout off = r;
    double& a = col < 0 ? off.uav(0, 6) : off.ugv(0, 3);
    a += 1e-3;
    EXPECT_GT(excess_of(evaluate_states(w, sc, off.uav, off.ugv).excess, "start_state"), 9e-4);
    a += 2 * 3.141592653589793 - 1e-3;
    EXPECT_LT(excess_of(evaluate_states(w, sc, off.uav, off.ugv).excess, "start_state"), 1e-9);
  }
}

TEST(EvaluateStates, RejectsWrongShapesAndChargesNonFiniteStates) {
  const World w = test::valley_world();
  const Scenario sc = test::valley_scenario(10);
  Rollout r = simulate(w, sc, MatrixRM::Zero(sc.N, 5));
  EXPECT_THROW(evaluate_states(w, sc, r.uav.topRows(10), r.ugv.topRows(10)),
               std::invalid_argument);
  EXPECT_THROW(evaluate_states(w, sc, r.uav.leftCols(6), r.ugv), std::invalid_argument);
  r.uav(4, 0) = std::numeric_limits<double>::quiet_NaN();
  const StateEvaluation e = evaluate_states(w, sc, r.uav, r.ugv);
  EXPECT_TRUE(std::isinf(e.terms.F) && std::isinf(e.terms.punish_constraints));
}
