// Helpers shared by the rl tests: byte snapshots of a component's state, to show that a failed load left it
// untouched, and a chi-square statistic for sampling-frequency tests.
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace rl
{
namespace test
{
template <typename T, typename... Args>
std::string bytesOf(const T& obj, Args... args)
{
  BinaryWriter w;
  obj.save(w, args...);
  return w.release();
}

/// Loads every strict prefix of `bytes` into `obj` and expects each to throw SerializationError and leave `obj`
/// exactly as it was. `stride` thins out the prefixes of large states.
template <typename T>
void expectTruncationsRejected(T& obj, const std::string& bytes, size_t stride = 1)
{
  const std::string before = bytesOf(obj);
  for (size_t n = 0; n < bytes.size(); n += stride)
  {
    BinaryReader r(bytes.data(), n, "prefix");
    EXPECT_THROW(obj.load(r), SerializationError) << "prefix of " << n << " bytes";
    ASSERT_EQ(bytesOf(obj), before) << "a failed load of " << n << " bytes changed the object";
  }
}

/// Expects load(bytes) to throw SerializationError whose message contains `needle`, and obj to stay unchanged.
template <typename T>
void expectLoadRejected(T& obj, const std::string& bytes, const std::string& needle)
{
  const std::string before = bytesOf(obj);
  BinaryReader r(bytes, "ctx");
  try
  {
    obj.load(r);
    ADD_FAILURE() << "load did not throw (expected '" << needle << "')";
  }
  catch (const SerializationError& e)
  {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
  EXPECT_EQ(bytesOf(obj), before) << "a failed load changed the object";
}

/// Pearson's chi-square statistic of observed counts against expected probabilities.
inline double chiSquare(const std::vector<double>& counts, const std::vector<double>& probs)
{
  double n = 0.0;
  for (double c : counts)
    n += c;
  double chi2 = 0.0;
  for (size_t i = 0; i < counts.size(); ++i)
  {
    const double e = n * probs[i];
    chi2 += (counts[i] - e) * (counts[i] - e) / e;
  }
  return chi2;
}

/// The 99.9% quantile of chi-square with 7 degrees of freedom (8 categories).
constexpr double kChi2Crit7Dof999 = 24.322;

}  // namespace test
}  // namespace rl
}  // namespace snake_rl
