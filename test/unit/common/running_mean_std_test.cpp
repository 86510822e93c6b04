// RunningMeanStd: SB3's numbers, batch versus sequential updates, the plain-count variant, save/load.
#include <gtest/gtest.h>

#include <cmath>

#include "snake_rl/common/error.h"
#include "snake_rl/common/random.h"
#include "snake_rl/common/running_mean_std.h"
#include "snake_rl/common/serialization.h"

using namespace snake_rl;

TEST(RunningMeanStd, StartsFromTheSb3Prior)
{
  RunningMeanStd rms(3);
  EXPECT_TRUE(rms.mean().isZero(0.0));
  EXPECT_TRUE(rms.var().isOnes(0.0));
  EXPECT_EQ(rms.count(), 1e-4);
  EXPECT_EQ(rms.dim(), 3);
}

TEST(RunningMeanStd, MatchesSb3NumbersForTwoBatches)
{
  // Literals printed by a pure-Python transcription of SB3's RunningMeanStd (epsilon 1e-4).
  RunningMeanStd rms(1);
  rms.updateBatch(Eigen::RowVector3d(1.0, 2.0, 4.0));
  EXPECT_NEAR(rms.mean()[0], 2.3332555581480614, 1e-15);
  EXPECT_NEAR(rms.var()[0], 1.5557185070376212, 1e-15);
  EXPECT_NEAR(rms.count(), 3.0001000000000002, 1e-15);
  rms.updateBatch(Eigen::RowVector2d(-3.0, 0.5));
  EXPECT_NEAR(rms.mean()[0], 0.89998200035999254, 1e-15);
  EXPECT_NEAR(rms.var()[0], 5.2399314010479854, 1e-14);
  EXPECT_NEAR(rms.count(), 5.0000999999999998, 1e-15);
}

TEST(RunningMeanStd, BatchUpdateEqualsSequentialUpdates)
{
  Rng rng(2);
  Eigen::MatrixXd data(2, 500);
  for (Eigen::Index c = 0; c < data.cols(); ++c)
    data.col(c) << normal(rng, 3.0, 0.5), normal(rng, -1000.0, 20.0);
  RunningMeanStd batch(2), sequential(2), chunks(2);
  batch.updateBatch(data);
  for (Eigen::Index c = 0; c < data.cols(); ++c)
    sequential.update(data.col(c));
  for (Eigen::Index c = 0; c < data.cols(); c += 100)
    chunks.updateBatch(data.middleCols(c, 100));
  for (const RunningMeanStd* other : {&sequential, &chunks})
  {
    EXPECT_NEAR(other->count(), batch.count(), 1e-9);
    for (int i = 0; i < 2; ++i)
    {
      EXPECT_NEAR(other->mean()[i], batch.mean()[i], 1e-12 * (1 + std::abs(batch.mean()[i])));
      EXPECT_NEAR(other->var()[i], batch.var()[i], 1e-10 * batch.var()[i]);
    }
  }
}

TEST(RunningMeanStd, PlainCountGivesTheSampleMomentsExactly)
{
  Eigen::MatrixXd data(1, 4);
  data << 2.0, 4.0, 4.0, 6.0;
  RunningMeanStd rms(1, 0.0);
  for (Eigen::Index c = 0; c < 4; ++c)
    rms.update(data.col(c));
  EXPECT_DOUBLE_EQ(rms.mean()[0], 4.0);
  EXPECT_DOUBLE_EQ(rms.var()[0], 2.0);  // population variance, like np.var
  EXPECT_EQ(rms.count(), 4.0);
}

TEST(RunningMeanStd, NormalizeScalesAndClips)
{
  RunningMeanStd rms(2, 0.0);
  rms.updateFromMoments(Eigen::Vector2d(1.0, -2.0), Eigen::Vector2d(4.0, 0.25), 10.0);
  const Eigen::VectorXd z = rms.normalize(Eigen::Vector2d(5.0, -1.0), 0.0);
  EXPECT_DOUBLE_EQ(z[0], 2.0);
  EXPECT_DOUBLE_EQ(z[1], 2.0);
  const Eigen::VectorXd c = rms.normalize(Eigen::Vector2d(101.0, -102.0), 0.0, 3.0);
  EXPECT_EQ(c[0], 3.0);
  EXPECT_EQ(c[1], -3.0);
  EXPECT_THROW(rms.normalize(Eigen::Vector3d::Zero()), ShapeError);
}

TEST(RunningMeanStd, RejectsBadInput)
{
  RunningMeanStd rms(2);
  EXPECT_THROW(rms.update(Eigen::Vector3d::Zero()), ShapeError);
  EXPECT_THROW(rms.updateBatch(Eigen::MatrixXd::Zero(3, 4)), ShapeError);
  EXPECT_THROW(rms.update(Eigen::Vector2d(0.0, std::nan(""))), InvalidArgument);
  EXPECT_THROW(rms.update(Eigen::Vector2d(INFINITY, 0.0)), InvalidArgument);
  EXPECT_EQ(rms.count(), 1e-4) << "rejected samples change nothing";
  rms.updateBatch(Eigen::MatrixXd(2, 0));
  EXPECT_EQ(rms.count(), 1e-4);
  EXPECT_THROW(RunningMeanStd(0), InvalidArgument);
  EXPECT_THROW(RunningMeanStd(2, -1.0), InvalidArgument);
}

TEST(RunningMeanStd, SaveLoadRoundTripsBitExactlyAndChecksTheDimension)
{
  Rng rng(6);
  RunningMeanStd rms(3);
  for (int i = 0; i < 77; ++i)
    rms.update(Eigen::Vector3d(normal(rng), normal(rng, 5, 2), uniform(rng, -1, 1)));
  BinaryWriter w;
  rms.save(w);
  RunningMeanStd back(3);
  BinaryReader r(w.buffer(), "rms");
  back.load(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_TRUE((back.mean().array() == rms.mean().array()).all());
  EXPECT_TRUE((back.var().array() == rms.var().array()).all());
  EXPECT_EQ(back.count(), rms.count());

  RunningMeanStd wrong(2);
  BinaryReader r2(w.buffer(), "rms");
  EXPECT_THROW(wrong.load(r2), SerializationError);
  EXPECT_EQ(wrong.count(), 1e-4);
}

TEST(RunningMeanStd, OneSampleUpdateEqualsABatchOfOne)
{
  // update() is the agents' per-step path (no temporaries); it gives updateFromMoments' numbers, bit for bit
  // where the compiler fuses no multiply-adds (the portable x86-64 build) and to the last bit elsewhere
  // (aarch64 fuses them: measured under qemu-aarch64).
  RunningMeanStd one(3);
  RunningMeanStd moments(3);
  Rng rng(7);
  for (int k = 0; k < 500; ++k)
  {
    const Eigen::Vector3d x(normal(rng, 5.0, 3.0), normal(rng, -100.0, 0.01), normal(rng));
    one.update(x);
    moments.updateFromMoments(x, Eigen::Vector3d::Zero(), 1.0);
#if defined(__FP_FAST_FMA) || defined(__aarch64__)
    ASSERT_TRUE(one.mean().isApprox(moments.mean(), 1e-14)) << "sample " << k;
    ASSERT_TRUE(one.var().isApprox(moments.var(), 1e-14)) << "sample " << k;
#else
    ASSERT_EQ(one.mean(), moments.mean()) << "sample " << k;
    ASSERT_EQ(one.var(), moments.var()) << "sample " << k;
#endif
    ASSERT_EQ(one.count(), moments.count());
  }
}

TEST(RunningMeanStd, AssignTakesValidStatisticsAndRefusesTheRest)
{
  RunningMeanStd rms(2);
  rms.assign(Eigen::Vector2d(1.0, -2.0), Eigen::Vector2d(4.0, 0.0), 10.0);
  EXPECT_EQ(rms.mean(), Eigen::Vector2d(1.0, -2.0));
  EXPECT_EQ(rms.var(), Eigen::Vector2d(4.0, 0.0));
  EXPECT_EQ(rms.count(), 10.0);
  EXPECT_THROW(rms.assign(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 1.0), ShapeError);
  EXPECT_THROW(rms.assign(Eigen::Vector2d::Zero(), Eigen::Vector2d(1.0, -1.0), 1.0), InvalidArgument);
  EXPECT_THROW(rms.assign(Eigen::Vector2d(std::nan(""), 0.0), Eigen::Vector2d::Ones(), 1.0), InvalidArgument);
  EXPECT_THROW(rms.assign(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(), 0.0), InvalidArgument);
  EXPECT_THROW(rms.assign(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(), INFINITY), InvalidArgument);
  EXPECT_EQ(rms.mean(), Eigen::Vector2d(1.0, -2.0)) << "a refused assign changes nothing";
  EXPECT_EQ(rms.count(), 10.0);
}
