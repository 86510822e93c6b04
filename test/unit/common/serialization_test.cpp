// Round trips and failure modes of the binary serialization and the checked container.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <random>

#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/common/state_archive.h"

using namespace snake_rl;

TEST(Crc32, MatchesKnownCheckValue)
{
  // The standard check value of CRC-32/ISO-HDLC for "123456789".
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926U);
}

TEST(BinarySerialization, RoundTripsValuesMatricesAndRngBitExactly)
{
  std::mt19937_64 rng(42);
  rng.discard(17);
  Eigen::MatrixXf m = Eigen::MatrixXf::Random(3, 5);
  Eigen::VectorXd v = Eigen::VectorXd::Random(4);
  BinaryWriter w;
  w.writeTag("section");
  w.write<double>(0.1);
  w.writeMatrix(m);
  w.writeMatrix(v);
  w.writeVector(std::vector<int32_t>{1, -2, 3});
  w.writeRng(rng);

  BinaryReader r(w.buffer(), "test");
  r.expectTag("section");
  EXPECT_EQ(r.read<double>(), 0.1);
  Eigen::MatrixXf m2(3, 5);
  r.readMatrix(m2);
  EXPECT_TRUE((m2.array() == m.array()).all());
  Eigen::VectorXd v2;
  r.readMatrix(v2, true);
  EXPECT_TRUE((v2.array() == v.array()).all());
  EXPECT_EQ(r.readVector<int32_t>(), (std::vector<int32_t>{1, -2, 3}));
  std::mt19937_64 rng2;
  r.readRng(rng2);
  EXPECT_EQ(rng2(), rng());
  EXPECT_TRUE(r.atEnd());
}

TEST(BinarySerialization, WrongTagShapeOrTruncationThrowsNamingContext)
{
  BinaryWriter w;
  w.writeTag("alpha");
  w.writeMatrix(Eigen::MatrixXf::Zero(2, 2));
  {
    BinaryReader r(w.buffer(), "ctx");
    try
    {
      r.expectTag("beta");
      FAIL() << "no throw";
    }
    catch (const SerializationError& e)
    {
      EXPECT_NE(std::string(e.what()).find("ctx"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find("beta"), std::string::npos);
    }
  }
  {
    BinaryReader r(w.buffer(), "ctx");
    r.expectTag("alpha");
    Eigen::MatrixXf wrong(3, 2);
    EXPECT_THROW(r.readMatrix(wrong), SerializationError);
  }
  const std::string cut = w.buffer().substr(0, w.buffer().size() - 3);
  BinaryReader r(cut, "ctx");
  r.expectTag("alpha");
  Eigen::MatrixXf m(2, 2);
  EXPECT_THROW(r.readMatrix(m), SerializationError);
}

TEST(BinarySerialization, ResizingReadRefusesAShapeTheTargetCannotTake)
{
  // Found by fuzz/checkpoint_fuzzer: a checkpoint whose PPO rollout buffer held a 2x3 matrix where a vector belongs
  // (readMatrixAs<VectorXf>). The resize failed Eigen's assertion; without assertions a vector took the matrix and a
  // fixed-size target (which cannot resize) was filled with the wrong number of elements.
  BinaryWriter w;
  w.writeMatrix(Eigen::MatrixXf::Ones(2, 3));
  w.writeMatrix(Eigen::MatrixXd::Ones(2, 1));
  const std::string bytes = w.buffer();
  {
    BinaryReader r(bytes, "ctx");
    Eigen::VectorXf v;
    try
    {
      r.readMatrix(v, true);
      FAIL() << "no throw";
    }
    catch (const SerializationError& e)
    {
      EXPECT_NE(std::string(e.what()).find("matrix is 2x3, expected Nx1"), std::string::npos) << e.what();
    }
  }
  {
    BinaryReader r(bytes, "ctx");
    Eigen::RowVectorXf row;
    EXPECT_THROW(r.readMatrix(row, true), SerializationError);
  }
  BinaryReader r(bytes, "ctx");
  Eigen::MatrixXf any;
  r.readMatrix(any, true);
  EXPECT_EQ(any.rows(), 2);
  EXPECT_EQ(any.cols(), 3);
  Eigen::Vector3d fixed;
  EXPECT_THROW(r.readMatrix(fixed, true), SerializationError);
}

TEST(BinarySerialization, ZeroBytesReadIntoAnEmptyBuffer)
{
  // Found by fuzz/sim_command_fuzzer under UBSan: Swimmer::loadState reads its model's `act` (na = 0) into an empty
  // vector, whose data() is null, and memcpy must not be given a null pointer even for 0 bytes. (Only a sanitizer
  // build sees it fail.)
  const std::string bytes = "ab";
  BinaryReader r(bytes, "ctx");
  std::vector<double> none;
  r.readBytes(none.data(), 0);
  r.readBytes(nullptr, 0);
  EXPECT_EQ(r.position(), 0U);
  char c = 0;
  r.readBytes(&c, 1);
  EXPECT_EQ(c, 'a');
}

namespace
{
// A state with one field of each kind the archives take, and a field added in format 2.
struct Sample
{
  bool flag = false;
  int32_t count = 0;
  Eigen::MatrixXf weights = Eigen::MatrixXf::Zero(2, 3);
  std::vector<uint8_t> done = std::vector<uint8_t>(2, 0);
  std::vector<double> free;
  std::string name;
  snake_rl::Rng rng{7};
  std::map<std::string, double> metrics;
  double late = -1.0;  // format 2
};

template <typename S, typename Archive>
void visitSample(S& s, Archive& a, int32_t dim)
{
  a.expect("dim", dim);
  a(s.flag);
  a(s.count);
  a(s.weights);
  a(s.done);
  if constexpr (Archive::kReading)
    a(resizable(s.free));
  else
    a(s.free);
  a(s.name);
  a(s.rng);
  a(s.metrics);
  if (a.version() >= 2)
    a(s.late);
}
}  // namespace

TEST(StateArchive, OneFieldListRoundTripsEveryKindAndReadsAnOlderFormat)
{
  Sample in;
  in.flag = true;
  in.count = -5;
  in.weights.setRandom();
  in.done = {1, 0};
  in.free = {1.5, 2.5, 3.5};
  in.name = "swimmer";
  in.rng.discard(11);
  in.metrics = {{"loss", 0.25}, {"std", 0.5}};
  in.late = 9.0;
  for (const uint32_t version : {2u, 1u})
  {
    BinaryWriter w;
    StateWriter writer(w, "sample", version);
    visitSample(in, writer, 4);
    BinaryReader r(w.buffer(), "test");
    Sample out;
    StateReader reader(r, "sample", version);
    visitSample(out, reader, 4);
    EXPECT_TRUE(r.atEnd());
    EXPECT_EQ(out.flag, in.flag);
    EXPECT_EQ(out.count, in.count);
    EXPECT_EQ(out.weights, in.weights);
    EXPECT_EQ(out.done, in.done);
    EXPECT_EQ(out.free, in.free);
    EXPECT_EQ(out.name, in.name);
    EXPECT_EQ(out.rng(), in.rng());
    EXPECT_EQ(out.metrics, in.metrics);
    EXPECT_EQ(out.late, version >= 2 ? 9.0 : -1.0);  // format 1 has no such field: the reader's stays
  }
}

TEST(StateArchive, AReaderRefusesAnotherShapeOrSizeNamingTheOwnerAndTheKey)
{
  Sample in;
  const auto written = [&](int32_t dim)
  {
    BinaryWriter w;
    StateWriter writer(w, "sample", 2);
    visitSample(in, writer, dim);
    return w.buffer();
  };
  const auto read_error = [](const std::string& bytes, Sample& out) -> std::string
  {
    BinaryReader r(bytes, "test");
    StateReader reader(r, "sample", 2);
    try
    {
      visitSample(out, reader, 4);
    }
    catch (const SerializationError& e)
    {
      return e.what();
    }
    return "";
  };
  Sample out;
  EXPECT_NE(read_error(written(5), out).find("sample dim is 5 in the data, 4 in this agent"), std::string::npos);
  in.done = {1, 1, 1};
  EXPECT_NE(read_error(written(4), out).find("sample has 3 elements where 2 belong"), std::string::npos);
  in.done = {1, 1};
  in.weights = Eigen::MatrixXf::Ones(3, 3);
  EXPECT_NE(read_error(written(4), out).find("matrix is 3x3, expected 2x3"), std::string::npos);
  in.weights = Eigen::MatrixXf::Ones(2, 3);
  // A flag byte other than 0 or 1 (the byte after dim) is refused rather than read as true.
  std::string flagged = written(4);
  flagged[sizeof(int32_t)] = 2;
  EXPECT_NE(read_error(flagged, out).find("sample has a flag of 2"), std::string::npos);
}

TEST(Container, RejectsBadMagicVersionKindTruncationAndCorruption)
{
  const std::string payload = "some payload bytes";
  const std::string ok = wrapContainer("SNAKERL1", 3, "network", payload);
  EXPECT_EQ(unwrapContainer(ok, "SNAKERL1", 3, "network", "f"), payload);
  EXPECT_THROW(unwrapContainer(ok, "OTHERMAG", 3, "network", "f"), SerializationError);
  EXPECT_THROW(unwrapContainer(ok, "SNAKERL1", 4, "network", "f"), SerializationError);
  EXPECT_THROW(unwrapContainer(ok, "SNAKERL1", 3, "checkpoint", "f"), SerializationError);
  EXPECT_THROW(unwrapContainer(ok.substr(0, ok.size() - 1), "SNAKERL1", 3, "network", "f"), SerializationError);
  EXPECT_THROW(unwrapContainer(ok.substr(0, 5), "SNAKERL1", 3, "network", "f"), SerializationError);
  std::string flipped = ok;
  flipped.back() ^= 0x01;
  EXPECT_THROW(unwrapContainer(flipped, "SNAKERL1", 3, "network", "f"), SerializationError);
}

TEST(FileIo, AtomicWriteReplacesContentAndMissingFileThrows)
{
  const std::string path = ::testing::TempDir() + "snake_rl_file_io_test.bin";
  writeFileAtomic(path, "first");
  writeFileAtomic(path, "second");
  EXPECT_EQ(readFile(path), "second");
  std::remove(path.c_str());
  EXPECT_THROW(readFile(path), IoError);
  EXPECT_THROW(writeFileAtomic("/nonexistent_dir_snake_rl/x.bin", "x"), IoError);
}

TEST(FileIo, AtomicWriteRemovesTheTemporariesOfDeadWritersOnly)
{
  const std::string path = ::testing::TempDir() + "snake_rl_file_io_stale.ckpt";
  // A writer that was SIGKILLed: a pid that does not exist (above the kernel's pid_max of 2^22).
  const std::string dead = path + ".tmp.4999999.123";
  // A write in progress in a live process: this one.
  const std::string live = path + ".tmp." + std::to_string(::getpid()) + ".456";
  const std::string other = path + "x.tmp.4999999.1";  // another file's temporary
  for (const std::string& f : {dead, live, other})
    std::ofstream(f) << "partial";
  writeFileAtomic(path, "whole");
  EXPECT_EQ(readFile(path), "whole");
  EXPECT_FALSE(std::ifstream(dead).good()) << "the dead writer's temporary was left";
  EXPECT_TRUE(std::ifstream(live).good()) << "a live writer's temporary was removed";
  EXPECT_TRUE(std::ifstream(other).good()) << "another file's temporary was removed";
  for (const std::string& f : {path, live, other})
    std::remove(f.c_str());
}
