#include "agplan/world.hpp"
#include "fixtures.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

using namespace agplan;

TEST(DistanceTransform, MatchesBruteForceOnRandomMasks) {
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    std::mt19937_64 gen(seed);
    const int rows = 5 + int(gen() % 20), cols = 5 + int(gen() % 20);
    GridB f(rows, cols);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) f(r, c) = (gen() % 7) == 0;
    const GridD d = distance_transform(f);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        double best = std::numeric_limits<double>::infinity();
        for (int rr = 0; rr < rows; ++rr)
          for (int cc = 0; cc < cols; ++cc)
            if (f(rr, cc)) best = std::min(best, std::hypot(double(rr - r), double(cc - c)));
        if (std::isinf(best)) EXPECT_TRUE(std::isinf(d(r, c)));
        else EXPECT_NEAR(d(r, c), best, 1e-12) << "seed " << seed << " at " << r << "," << c;
      }
  }
}

TEST(World, BilinearIsExactOnARamp) {
  GridD H(10, 12);
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 12; ++c) H(r, c) = 3.0 * (c * 2.0 + 5) - 0.5 * (r * 2.0 - 7);
  World w(H, GridB::Constant(10, 12, true), 2.0, Vec2(5, -7), {});
  std::mt19937_64 gen(1);
  std::uniform_real_distribution<double> ux(5, 5 + 22), uy(-7, -7 + 18);
  for (int k = 0; k < 200; ++k) {
    const double x = ux(gen), y = uy(gen);
    EXPECT_NEAR(w.height(x, y), 3.0 * x - 0.5 * y, 1e-9);
  }
}

TEST(World, ClearanceAndNoFlyFields) {
  const World w = test::valley_world();
  // Road |y - 60| <= 12; the nearest obstacle centre from the road centre is 14 m away.
  EXPECT_NEAR(w.clearance(100, 60), 14.0, 1e-9);
  EXPECT_LT(w.nofly_distance(190, 60), 0.0);
  EXPECT_GT(w.nofly_distance(100, 60), 50.0);
  EXPECT_TRUE(w.in_nofly(190, 60));
  EXPECT_FALSE(w.in_nofly(170, 60));
  // The map border counts as an obstacle for the UGV.
  EXPECT_NEAR(w.clearance(0, 60), 2.0, 1e-9);
}

TEST(World, RejectsBadInputNamingTheField) {
  GridD H = GridD::Zero(4, 4);
  try {
    World w(H, GridB::Constant(4, 3, true), 2.0, Vec2(0, 0), {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("drivable"), std::string::npos);
  }
  EXPECT_THROW(World(H, GridB::Constant(4, 4, true), -1.0, Vec2(0, 0), {}), std::invalid_argument);
  H(1, 1) = std::nan("");
  EXPECT_THROW(World(H, GridB::Constant(4, 4, true), 1.0, Vec2(0, 0), {}), std::invalid_argument);
}
