// nn_vs_libtorch's AVX-512 FMA-peak block (fma_peak.h); compiled with SNAKE_RL_AVX512_FLAGS, run only on the
// avx512 path. Like the library's SIMD files it includes no header with inline code (src/nn/simd.h says why).
#include "fma_peak.h"

#if defined(__x86_64__)
#if !defined(__AVX512F__) || !defined(__FMA__)
#error "fma_peak_avx512.cpp needs SNAKE_RL_AVX512_FLAGS (CMakeLists.txt)"
#endif
#include <immintrin.h>

namespace fma_peak
{
namespace
{
// Independent accumulator chains, enough to cover FMA latency times the number of FMA pipes on current cores
// (4 cycles x 2 pipes = 8 in flight); 24 zmm accumulators plus the two constants fit the 32 registers, so the
// loop is nothing but FMAs.
constexpr int kChains = 24;

inline float sum16(__m512 a)  // not _mm512_reduce_add_ps: GCC 12 warns inside it (GCC bug 105593)
{
  alignas(64) float f[16];
  _mm512_store_ps(f, a);
  float s = 0.0f;
  for (float x : f)
    s += x;
  return s;
}

// The chains are function parameters, not an array: GCC keeps an array of vectors in memory and stores every
// element back on each iteration, which turns the loop into a store-bound one (a third of the peak).
template <typename... V>
float chains(long iterations, __m512 a, __m512 b, V... acc)
{
  for (long i = 0; i < iterations; ++i)
    ((acc = _mm512_fmadd_ps(acc, a, b)), ...);
  return (sum16(acc) + ...);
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
float start(long iterations, __m512 a, __m512 b, Seq<I...> /*chains*/)
{
  return chains(iterations, a, b, _mm512_set1_ps(0.001f * static_cast<float>(I))...);
}

float run(long iterations)
{
  // acc = acc * a + b converges to b / (1 - a) = 1: no overflow, no denormals.
  return start(iterations, _mm512_set1_ps(0.999f), _mm512_set1_ps(0.001f), MakeSeq<kChains>::type());
}

const Kernel kKernel{"AVX-512 FMA", 16, kChains, run};
}  // namespace

const Kernel* avx512()
{
  return &kKernel;
}
}  // namespace fma_peak

#else

const fma_peak::Kernel* fma_peak::avx512()
{
  return nullptr;
}

#endif
