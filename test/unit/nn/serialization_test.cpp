// Network serialization: bit-exact round trips through BinaryWriter/Reader and files, and clear rejection
// of other architectures, other scalar types, corrupt and truncated files.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/nn/mlp.h"

using namespace snake_rl;
using namespace snake_rl::nn;

namespace
{
MlpConfig criticConfig()
{
  MlpConfig c{{8, 200, 200, 1}, Activation::Relu};
  c.side_input_dim = 2;
  c.side_input_layer = 1;
  return c;
}

std::string tempPath(const std::string& name)
{
  return ::testing::TempDir() + "snake_rl_nn_" + name;
}

bool bitEqual(const Eigen::Ref<const Eigen::VectorXf>& a, const Eigen::Ref<const Eigen::VectorXf>& b)
{
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0;
}
}  // namespace

TEST(MlpSerialization, FlatVectorRoundTripIsBitExact)
{
  Rng rng(1);
  Mlp<float> net(criticConfig(), InitConfig(), rng);
  BinaryWriter w;
  net.save(w);

  Mlp<float> same(criticConfig());
  BinaryReader r(w.buffer(), "buffer");
  same.load(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_TRUE(bitEqual(same.params(), net.params()));

  BinaryReader r2(w.buffer(), "buffer");
  const Mlp<float> built = Mlp<float>::fromReader(r2);
  EXPECT_EQ(built.config(), criticConfig());
  EXPECT_TRUE(bitEqual(built.params(), net.params()));

  // Every head round-trips too.
  for (const Head head : {Head::Dueling, Head::Gaussian})
  {
    Mlp<double> h(MlpConfig{{4, 6, 3}, Activation::Tanh, Activation::Identity, head}, InitConfig(), rng);
    BinaryWriter hw;
    h.save(hw);
    BinaryReader hr(hw.buffer(), "head");
    const Mlp<double> back = Mlp<double>::fromReader(hr);
    EXPECT_EQ(back.config().head, head);
    EXPECT_TRUE((back.params().array() == h.params().array()).all());
  }
}

TEST(MlpSerialization, FileRoundTripIsBitExact)
{
  Rng rng(2);
  Mlp<float> net(criticConfig(), InitConfig(), rng);
  const std::string path = tempPath("round_trip.net");
  net.saveFile(path);
  Mlp<float> loaded(criticConfig());
  loaded.loadFile(path);
  EXPECT_TRUE(bitEqual(loaded.params(), net.params()));
  EXPECT_TRUE(bitEqual(Mlp<float>::fromFile(path).params(), net.params()));
  // The container says what it is.
  EXPECT_EQ(readFile(path).substr(0, 8), "SNAKERL1");
  std::remove(path.c_str());
}

TEST(MlpSerialization, WrongArchitectureFileIsRejectedWithBothArchitecturesNamed)
{
  Rng rng(3);
  Mlp<float> net(criticConfig(), InitConfig(), rng);
  const std::string path = tempPath("arch.net");
  net.saveFile(path);

  MlpConfig other = criticConfig();
  other.sizes.assign({8, 100, 100, 1});
  Mlp<float> wrong(other);
  const Eigen::VectorXf before = wrong.params();
  try
  {
    wrong.loadFile(path);
    FAIL() << "no throw";
  }
  catch (const SerializationError& e)
  {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("8-200-200-1"), std::string::npos) << what;
    EXPECT_NE(what.find("8-100-100-1"), std::string::npos) << what;
  }
  EXPECT_TRUE(bitEqual(wrong.params(), before)) << "a failed load must leave the network untouched";

  // Same sizes, other activation or side input: still another architecture.
  MlpConfig tanh_config = criticConfig();
  tanh_config.hidden = Activation::Tanh;
  EXPECT_THROW(Mlp<float>(tanh_config).loadFile(path), SerializationError);
  MlpConfig no_side = criticConfig();
  no_side.side_input_dim = 0;
  EXPECT_THROW(Mlp<float>(no_side).loadFile(path), SerializationError);
  // A float network is not read as double.
  EXPECT_THROW(Mlp<double>(criticConfig()).loadFile(path), SerializationError);
  std::remove(path.c_str());
}

TEST(MlpSerialization, CorruptOrTruncatedFileIsRejected)
{
  Rng rng(4);
  Mlp<float> net(MlpConfig{{4, 20, 20, 2}}, InitConfig(), rng);
  const std::string path = tempPath("corrupt.net");
  net.saveFile(path);
  const std::string good = readFile(path);

  std::string flipped = good;
  flipped[flipped.size() / 2] ^= 0x10;  // a bit inside the parameters
  writeFileAtomic(path, flipped);
  Mlp<float> target(MlpConfig{{4, 20, 20, 2}});
  EXPECT_THROW(target.loadFile(path), SerializationError);
  EXPECT_THROW(Mlp<float>::fromFile(path), SerializationError);

  writeFileAtomic(path, good.substr(0, good.size() - 7));
  EXPECT_THROW(target.loadFile(path), SerializationError);
  EXPECT_EQ(target.params().squaredNorm(), 0.0f);

  std::remove(path.c_str());
  EXPECT_THROW(target.loadFile(path), IoError);
}

TEST(MlpSerialization, CorruptSizesInABufferFailBeforeAllocating)
{
  // A buffer has no checksum: a size list damaged into 10^6 x 10^6 must be rejected by size, not by bad_alloc.
  Rng rng(5);
  Mlp<float> net(MlpConfig{{4, 20, 2}}, InitConfig(), rng);
  auto craft = [&](int64_t in, int64_t hidden, int64_t out)
  {
    BinaryWriter w;  // the layout save() writes
    w.writeTag("snake_rl.nn.Mlp");
    w.write<uint8_t>(sizeof(float));
    w.write<uint64_t>(3);
    w.write<int64_t>(in);
    w.write<int64_t>(hidden);
    w.write<int64_t>(out);
    w.write<uint8_t>(1);  // relu
    w.write<uint8_t>(0);  // identity
    w.write<uint8_t>(0);  // plain
    w.write<int64_t>(0);  // no side input
    w.write<int64_t>(1);
    w.writeMatrix(net.params());
    return w.release();
  };
  const std::string valid = craft(4, 20, 2);
  BinaryReader ok(valid, "buffer");
  EXPECT_TRUE((Mlp<float>::fromReader(ok).params().array() == net.params().array()).all());

  const std::string corrupt = craft(4, 1000000, 1000000);
  BinaryReader bad(corrupt, "buffer");
  try
  {
    Mlp<float>::fromReader(bad);
    FAIL() << "no throw";
  }
  catch (const SerializationError& e)
  {
    EXPECT_NE(std::string(e.what()).find("4-1000000-1000000"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("needs 1000006000000 parameters"), std::string::npos) << e.what();
  }
  // Found by fuzz/checkpoint_fuzzer (UBSan): a damaged DQN checkpoint whose sizes ask for ~2.6e19 parameters, more
  // than a uint64_t holds; the message converted that count to an integer (undefined behaviour; in practice a
  // wrong number).
  const std::string huge = craft(4, int64_t{1} << 32, int64_t{1} << 32);
  BinaryReader worse(huge, "buffer");
  try
  {
    Mlp<float>::fromReader(worse);
    FAIL() << "no throw";
  }
  catch (const SerializationError& e)
  {
    EXPECT_NE(std::string(e.what()).find("needs 1.84467440994794e+19 parameters"), std::string::npos) << e.what();
  }
}
