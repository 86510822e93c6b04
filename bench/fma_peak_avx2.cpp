// nn_vs_libtorch's AVX2 FMA-peak block (fma_peak.h); compiled with SNAKE_RL_AVX2_FLAGS, run only on the
// avx2 path. Like the library's SIMD files it includes no header with inline code (src/nn/simd.h says why).
#include "fma_peak.h"

#if defined(__x86_64__)
#if !defined(__AVX2__) || !defined(__FMA__)
#error "fma_peak_avx2.cpp needs SNAKE_RL_AVX2_FLAGS (CMakeLists.txt)"
#endif
#include <immintrin.h>

namespace fma_peak
{
namespace
{
// Independent accumulator chains, enough to cover FMA latency times the number of FMA pipes on current cores
// (4 cycles x 2 pipes = 8 in flight); 12 ymm accumulators plus the two constants fit the 16 registers, so the
// loop is nothing but FMAs.
constexpr int kChains = 12;

inline float sum8(__m256 a)
{
  alignas(32) float f[8];
  _mm256_store_ps(f, a);
  float s = 0.0f;
  for (float x : f)
    s += x;
  return s;
}

// The chains are function parameters, not an array: GCC keeps an array of vectors in memory and stores every
// element back on each iteration, which turns the loop into a store-bound one (a third of the peak).
template <typename... V>
float chains(long iterations, __m256 a, __m256 b, V... acc)
{
  for (long i = 0; i < iterations; ++i)
    ((acc = _mm256_fmadd_ps(acc, a, b)), ...);
  return (sum8(acc) + ...);
}

template <int... I>
struct Seq
{
};
template <int N, int... I>
struct MakeSeq : MakeSeq<N - 1, N - 1, I...>
{
};
template <int... I>
struct MakeSeq<0, I...>
{
  using type = Seq<I...>;
};

template <int... I>
float start(long iterations, __m256 a, __m256 b, Seq<I...> /*chains*/)
{
  return chains(iterations, a, b, _mm256_set1_ps(0.001f * static_cast<float>(I))...);
}

float run(long iterations)
{
  // acc = acc * a + b converges to b / (1 - a) = 1: no overflow, no denormals.
  return start(iterations, _mm256_set1_ps(0.999f), _mm256_set1_ps(0.001f), MakeSeq<kChains>::type());
}

const Kernel kKernel{"AVX2 FMA", 8, kChains, run};
}  // namespace

const Kernel* avx2()
{
  return &kKernel;
}
}  // namespace fma_peak

#else

const fma_peak::Kernel* fma_peak::avx2()
{
  return nullptr;
}

#endif
