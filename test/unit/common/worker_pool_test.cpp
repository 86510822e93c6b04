// WorkerPool: every item runs exactly once on its fixed thread, errors come back in index order, and the pool
// survives many back-to-back runs (the trainer's per-step pattern) and idle gaps that make workers block.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/worker_pool.h"

using snake_rl::WorkerPool;

TEST(WorkerPool, RunsEveryItemOnceOnItsOwnThread)
{
  WorkerPool pool(3);
  ASSERT_EQ(pool.threads(), 3);
  for (size_t n : {0U, 1U, 2U, 3U, 7U, 64U})
  {
    std::vector<int> hits(n, 0);
    std::vector<std::thread::id> ids(n);
    pool.run(n,
             [&](size_t i)
             {
               ++hits[i];
               ids[i] = std::this_thread::get_id();
             });
    for (size_t i = 0; i < n; ++i)
    {
      EXPECT_EQ(hits[i], 1) << "item " << i << " of " << n;
      EXPECT_EQ(ids[i], ids[i % 3]) << "item " << i << " left its thread";
    }
    if (n >= 3)
    {
      EXPECT_EQ(ids[0], std::this_thread::get_id()) << "the caller takes thread 0's share";
    }
  }
}

TEST(WorkerPool, RethrowsTheLowestFailingItemAfterAllFinished)
{
  WorkerPool pool(2);
  std::atomic<int> ran{0};
  try
  {
    pool.run(6,
             [&](size_t i)
             {
               ++ran;
               if (i == 3 || i == 4)
                 throw snake_rl::InvalidArgument("item " + std::to_string(i));
             });
    FAIL() << "expected a throw";
  }
  catch (const snake_rl::InvalidArgument& e)
  {
    EXPECT_STREQ(e.what(), "item 3");
  }
  EXPECT_EQ(ran.load(), 6);
  // Still usable.
  std::atomic<int> again{0};
  pool.run(4, [&](size_t) { ++again; });
  EXPECT_EQ(again.load(), 4);
}

TEST(WorkerPool, ManyShortRunsAndIdleGaps)
{
  WorkerPool pool(2);
  std::vector<long> sums(2, 0);
  for (int r = 0; r < 20000; ++r)
  {
    pool.run(2, [&](size_t i) { sums[i] += static_cast<long>(i) + 1; });
    if (r % 5000 == 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // long enough for the worker to block
  }
  EXPECT_EQ(sums[0], 20000);
  EXPECT_EQ(sums[1], 40000);
}

TEST(WorkerPool, OneThreadRunsInline)
{
  WorkerPool pool(1);
  EXPECT_EQ(pool.threads(), 1);
  std::thread::id id;
  pool.run(1, [&](size_t) { id = std::this_thread::get_id(); });
  EXPECT_EQ(id, std::this_thread::get_id());
  EXPECT_THROW(WorkerPool(-1), snake_rl::InvalidArgument);
}
