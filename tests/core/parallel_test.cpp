#include "core/parallel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace stevedore {
namespace {

TEST(Parallel, EveryIndexOnceWhateverTheThreads) {
  for (int threads : {1, 2, 5}) {
    std::vector<int> seen(1000, 0);
    ParallelBlocks(seen.size(), threads, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) ++seen[i];
    });
    ParallelTasks(seen.size(), threads, [&](size_t i) { ++seen[i]; });
    for (size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], 2) << i << ", " << threads;
  }
}

// An exception on a worker thread used to end the process (std::terminate); it now reaches
// the caller, after every thread has joined, whichever thread threw.
TEST(Parallel, AnExceptionOnAnyThreadReachesTheCaller) {
  for (int threads : {1, 2, 4}) {
    for (size_t thrower : {size_t{0}, size_t{999}}) {
      std::atomic<int> calls{0};
      EXPECT_THROW(ParallelTasks(1000, threads,
                                 [&](size_t i) {
                                   ++calls;
                                   if (i == thrower) throw std::length_error("task");
                                 }),
                   std::length_error)
          << threads << " threads, task " << thrower;
      EXPECT_LE(calls.load(), 1000);
      EXPECT_THROW(ParallelBlocks(1000, threads,
                                  [&](size_t b, size_t e) {
                                    if (thrower >= b && thrower < e) throw std::bad_alloc();
                                  }),
                   std::bad_alloc)
          << threads << " threads, block of " << thrower;
    }
  }
}

}  // namespace
}  // namespace stevedore
