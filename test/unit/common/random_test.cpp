// common/random.h: the one seed derivation of the package and the stateless draws.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>

#include "snake_rl/common/random.h"

using namespace snake_rl;

TEST(StreamSeed, IsFixedForAGivenSeedStreamAndDomain)
{
  // Every seeded result of the package (agents' init, replay sampling, exploration) goes through these values:
  // a change here changes every documented run, so it must be deliberate.
  EXPECT_EQ(streamSeed(1, 0), UINT64_C(13990704927042618759));
  EXPECT_EQ(streamSeed(1, 1), UINT64_C(7663924775176451978));
  EXPECT_EQ(streamSeed(1, 0, 0x70706fU), UINT64_C(13984887427158606577));
  EXPECT_EQ(streamSeed(UINT64_C(0x123456789abcdef0), 5, 0x64647067U), UINT64_C(12252483800685850738));
}

TEST(StreamSeed, SeparatesSeedsStreamsAndDomains)
{
  std::set<uint64_t> seen;
  int n = 0;
  for (uint64_t seed : {UINT64_C(0), UINT64_C(1), UINT64_C(2), UINT64_C(1) << 32U, UINT64_C(0xffffffffffffffff)})
    for (uint64_t stream = 0; stream < 8; ++stream)
      for (uint32_t domain : {0U, 1U, 0x70706fU, 0x64647067U})
      {
        seen.insert(streamSeed(seed, stream, domain));
        ++n;
      }
  EXPECT_EQ(static_cast<int>(seen.size()), n) << "two (seed, stream, domain) triples share a stream seed";
  // The high half of the seed counts: seeds 1 and 1 + 2^32 differ.
  EXPECT_NE(streamSeed(1, 0), streamSeed((UINT64_C(1) << 32U) + 1, 0));
}

TEST(Draws, StayInTheirRanges)
{
  Rng rng(3);
  for (int k = 0; k < 10000; ++k)
  {
    const double u = uniform01(rng);
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const double v = uniform(rng, -2.0, 3.0);
    ASSERT_GE(v, -2.0);
    ASSERT_LT(v, 3.0);
    ASSERT_LT(uniformIndex(rng, 7), 7U);
    ASSERT_TRUE(std::isfinite(normal(rng)));
  }
}
