// The pool that shares a pass's blocks (work_pool.hpp): every index runs exactly once per
// pass, whatever the threads and the mode, and a body's exception reaches the caller.
#include "work_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <vector>

namespace {

using agplan::detail::WorkPool;

void every_index_once(int threads) {
  WorkPool pool(threads);
  std::vector<std::atomic<int>> hits(97);
  std::vector<int> expected(hits.size(), 0);
  for (int pass = 0; pass < 3000; ++pass) {
    const long count = 1 + (pass * 37) % long(hits.size());
    pool.run(count, [&](long i, int worker) {
      ASSERT_GE(worker, 0);
      ASSERT_LT(worker, threads);
      hits[std::size_t(i)].fetch_add(1, std::memory_order_relaxed);
    });
    for (long i = 0; i < count; ++i) ++expected[std::size_t(i)];
    // Everything of this pass has run when run() returns.
    for (std::size_t i = 0; i < hits.size(); ++i)
      ASSERT_EQ(hits[i].load(), expected[i]) << "pass " << pass << " index " << i;
  }
  EXPECT_EQ(pool.passes(), 3000);
}

TEST(WorkPool, EveryIndexRunsOncePerPassAdaptive) {
  unsetenv("AGPLAN_POOL");
  every_index_once(1);
  every_index_once(2);
  every_index_once(4);
}

TEST(WorkPool, EveryIndexRunsOncePerPassShared) {
  setenv("AGPLAN_POOL", "shared", 1);
  every_index_once(2);
  every_index_once(3);
  WorkPool pool(2);
  for (int pass = 0; pass < 100; ++pass) pool.run(8, [](long, int) {});
  EXPECT_EQ(pool.solo_passes(), 0);  // forced sharing never goes solo
  unsetenv("AGPLAN_POOL");
}

TEST(WorkPool, ExceptionReachesTheCallerAndThePoolGoesOn) {
  setenv("AGPLAN_POOL", "shared", 1);
  WorkPool pool(2);
  EXPECT_THROW(pool.run(50, [](long i, int) {
                 if (i == 31) throw std::runtime_error("block 31");
               }),
               std::runtime_error);
  std::atomic<long> sum{0};
  pool.run(50, [&](long i, int) { sum += i; });
  EXPECT_EQ(sum.load(), 49 * 50 / 2);
  unsetenv("AGPLAN_POOL");
}

}  // namespace
