// The one random engine of the package and stateless draws from it. Every component owns a seeded `Rng`;
// the draws below keep no hidden state (unlike std::normal_distribution's cached pair), so saving the
// engine alone (BinaryWriter::writeRng) is enough to continue a random stream exactly.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace snake_rl
{
using Rng = std::mt19937_64;

/// The seed of one component's stream, derived from a run's seed: `stream` numbers the consumers of one owner
/// (network init, replay sampling, exploration, ...) and `domain` tells owners apart (each agent has its own),
/// so a component that draws more or less often never shifts another's numbers. std::seed_seq over the seed's
/// two halves, the stream and, when nonzero, the domain; the first draw of an engine seeded with that.
inline uint64_t streamSeed(uint64_t seed, uint64_t stream, uint32_t domain = 0)
{
  const auto lo = static_cast<uint32_t>(seed);
  const auto hi = static_cast<uint32_t>(seed >> 32U);
  const auto index = static_cast<uint32_t>(stream);
  if (domain == 0)
  {
    std::seed_seq seq{lo, hi, index};
    return Rng(seq)();
  }
  std::seed_seq seq{lo, hi, index, domain};
  return Rng(seq)();
}

/// Uniform in [0, 1) with 53 random bits.
inline double uniform01(Rng& rng)
{
  return static_cast<double>(rng() >> 11U) * 0x1.0p-53;
}

/// Uniform in [lo, hi).
inline double uniform(Rng& rng, double lo, double hi)
{
  return lo + (hi - lo) * uniform01(rng);
}

/// Standard normal by Box-Muller, two engine draws per call, no cached second value.
inline double normal(Rng& rng)
{
  double u1 = uniform01(rng);
  const double u2 = uniform01(rng);
  if (u1 <= 0.0)
    u1 = 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

inline double normal(Rng& rng, double mean, double stddev)
{
  return mean + stddev * normal(rng);
}

/// Uniform integer in [0, n) without modulo bias (n > 0).
inline uint64_t uniformIndex(Rng& rng, uint64_t n)
{
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x;
  do
    x = rng();
  while (x >= limit);
  return x % n;
}

}  // namespace snake_rl
