// Hand-written AVX2 + FMA float kernels for the dense layers: the 8-wide counterpart of kernels_avx512.cpp,
// with the same functions and semantics (simd.h's Kernels table), for CPUs without AVX-512 (Intel Haswell
// to Alder Lake, AMD Zen 1-3) and for comparison on those with it. Same scheme: no packing; a (16 x 6)
// block of the result in 12 of the 16 ymm registers (or (8 x 12) for a remainder panel) while one operand
// streams column by column and the other is broadcast; bias and activation in the forward store; dX computed
// as (delta^T w) and transposed back in registers on its way out, with the previous layer's activation
// derivative; dW accumulated (+=). AVX2 has no mask registers: partial vectors are loaded with vmaskmovps
// (fault-free beyond the mask) and stored in 4-, 2- and 1-lane pieces, never with vmaskmovps stores (slow
// on AMD). Also Adam's fused step.
//
// This file alone is compiled with SNAKE_RL_AVX2_FLAGS (CMakeLists.txt) and runs only when simd.cpp found
// AVX, AVX2 and FMA on the CPU. It must not include Eigen or any standard header with inline code (simd.h
// says why): raw pointers and intrinsics only, helpers in anonymous namespaces.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include "simd.h"

#if defined(__x86_64__)
#if !defined(__AVX2__) || !defined(__FMA__)
#error "kernels_avx2.cpp needs its own compile options (SNAKE_RL_AVX2_FLAGS in CMakeLists.txt)"
#endif
#define SNAKE_RL_NN_BUILD_AVX2 1
#include <immintrin.h>
#else
#define SNAKE_RL_NN_BUILD_AVX2 0
#endif

#if SNAKE_RL_NN_BUILD_AVX2

namespace snake_rl
{
namespace nn
{
namespace detail
{
namespace simd
{
namespace
{
#define SNAKE_RL_UNROLL _Pragma("GCC unroll 16")

constexpr int kLanes = 8;

inline Index imin(Index a, Index b)
{
  return a < b ? a : b;
}

inline Index clampLanes(Index n)
{
  return n <= 0 ? 0 : (n >= kLanes ? kLanes : n);
}

// kMaskTable + 8 - n holds n all-ones lanes, then zeros: the vmaskmovps mask of the first n lanes.
alignas(32) constexpr int kMaskTable[16] = {-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0};

inline __m256i laneMask(Index n)
{
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kMaskTable + kLanes - clampLanes(n)));
}

// The first n lanes of v to p (0 <= n <= 8), in 4-, 2- and 1-lane pieces.
inline void storeFirst(float* p, __m256 v, Index n)
{
  if (n >= kLanes)
  {
    _mm256_storeu_ps(p, v);
    return;
  }
  __m128 part = _mm256_castps256_ps128(v);
  if (n >= 4)
  {
    _mm_storeu_ps(p, part);
    part = _mm256_extractf128_ps(v, 1);
    p += 4;
    n -= 4;
  }
  if (n >= 2)
  {
    _mm_storel_pi(reinterpret_cast<__m64*>(p), part);
    part = _mm_movehl_ps(part, part);
    p += 2;
    n -= 2;
  }
  if (n >= 1)
    _mm_store_ss(p, part);
}

enum class Store
{
  Overwrite,   // c = act(bias + a b), or act(a b) without a bias
  Accumulate,  // c += a b
  Transposed,  // c^T = a b: element (m, n) goes to c[n + m * ldc]
};

constexpr bool isTransposed(Store s)
{
  return s == Store::Transposed;
}

// Eigen's float tanh (generic_fast_tanh_float with its FMA clamp, Eigen 3.4): a 13/6 rational approximation on
// [-7.9988, 7.9988], x itself below 4e-4, NaN propagated; the same function as the generic path's .tanh().
inline __m256 tanh8(__m256 a)
{
  const __m256 x =
      _mm256_max_ps(_mm256_set1_ps(-7.99881172180175781f), _mm256_min_ps(_mm256_set1_ps(7.99881172180175781f), a));
  const __m256 abs_a = _mm256_and_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFFFFFF)));
  const __m256 tiny = _mm256_cmp_ps(abs_a, _mm256_set1_ps(0.0004f), _CMP_LT_OQ);
  const __m256 x2 = _mm256_mul_ps(x, x);
  __m256 p = _mm256_fmadd_ps(x2, _mm256_set1_ps(-2.76076847742355e-16f), _mm256_set1_ps(2.00018790482477e-13f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(-8.60467152213735e-11f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(5.12229709037114e-08f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(1.48572235717979e-05f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(6.37261928875436e-04f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(4.89352455891786e-03f));
  p = _mm256_mul_ps(x, p);
  __m256 q = _mm256_fmadd_ps(x2, _mm256_set1_ps(1.19825839466702e-06f), _mm256_set1_ps(1.18534705686654e-04f));
  q = _mm256_fmadd_ps(x2, q, _mm256_set1_ps(2.26843463243900e-03f));
  q = _mm256_fmadd_ps(x2, q, _mm256_set1_ps(4.89352518554385e-03f));
  return _mm256_blendv_ps(_mm256_div_ps(p, q), x, tiny);
}

template <Act A>
inline __m256 applyActivation(__m256 x)
{
  if constexpr (A == Act::Relu)
    return _mm256_max_ps(x, _mm256_setzero_ps());
  else if constexpr (A == Act::Tanh)
    return tanh8(x);
  else
    return x;
}

// g * act'(y) in the lanes of `apply` (all ones or all zeros per lane), g elsewhere (the side-input rows of a
// layer have no activation).
template <Act A>
inline __m256 timesDerivative(__m256 g, __m256 y, __m256 apply)
{
  if constexpr (A == Act::Relu)
    return _mm256_blendv_ps(g, _mm256_and_ps(g, _mm256_cmp_ps(y, _mm256_setzero_ps(), _CMP_GT_OQ)), apply);
  else if constexpr (A == Act::Tanh)
    return _mm256_blendv_ps(g, _mm256_mul_ps(g, _mm256_fnmadd_ps(y, y, _mm256_set1_ps(1.0f))), apply);
  else
    return g;
}

// In place: r[i] holds row i of an 8 x 8 block on entry and column i on exit.
inline void transpose8(__m256 r[8])
{
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]);
  const __m256 t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]);
  const __m256 t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]);
  const __m256 t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]);
  const __m256 t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 s0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s4 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s5 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s6 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s7 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(3, 2, 3, 2));
  r[0] = _mm256_permute2f128_ps(s0, s4, 0x20);
  r[1] = _mm256_permute2f128_ps(s1, s5, 0x20);
  r[2] = _mm256_permute2f128_ps(s2, s6, 0x20);
  r[3] = _mm256_permute2f128_ps(s3, s7, 0x20);
  r[4] = _mm256_permute2f128_ps(s0, s4, 0x31);
  r[5] = _mm256_permute2f128_ps(s1, s5, 0x31);
  r[6] = _mm256_permute2f128_ps(s2, s6, 0x31);
  r[7] = _mm256_permute2f128_ps(s3, s7, 0x31);
}

// Where a block of C goes and what happens on the way. `c`, `bias` and `y` point at the block's first element
// (the caller offsets them); `y` is laid out like the destination (same element positions, its own ld).
struct Out
{
  float* c;
  Index ldc;
  const float* bias;  // Overwrite: one per row of C, or nullptr for none
  const float* y;     // Derivative epilogue: the activations whose derivative scales the result
  Index ldy;
  Index scaled;  // Derivative epilogue: how many destination rows, counted from this block's first, are scaled
};

// One register block of C: rows [0, 8 MV) (the last vector holding `last` valid rows, all 8 unless Partial),
// columns [0, NR).
//   C(m, n) (+)= sum_k A(m, k) B(k, n),  A column-major (lda),  B(k, n) = b[k * bsk + n * bsn].
// Deriv = false: Overwrite stores act(C + bias); Deriv = true: Overwrite and Transposed store C * act'(y).
template <int MV, int NR, Store S, Act A, bool Deriv, bool Partial>
inline void tile(Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn, const Out& out,
                 Index last)
{
  const __m256i mask = laneMask(last);
  __m256 acc[MV][NR];
  SNAKE_RL_UNROLL
  for (int v = 0; v < MV; ++v)
  {
    __m256 init = _mm256_setzero_ps();
    if (S == Store::Overwrite && out.bias != nullptr)
      init = Partial && v == MV - 1 ? _mm256_maskload_ps(out.bias + kLanes * v, mask)
                                    : _mm256_loadu_ps(out.bias + kLanes * v);
    SNAKE_RL_UNROLL
    for (int j = 0; j < NR; ++j)
      acc[v][j] = init;
  }
  for (Index k = 0; k < depth; ++k)
  {
    __m256 av[MV];
    SNAKE_RL_UNROLL
    for (int v = 0; v < MV; ++v)
      av[v] = Partial && v == MV - 1 ? _mm256_maskload_ps(a + kLanes * v, mask) : _mm256_loadu_ps(a + kLanes * v);
    a += lda;
    SNAKE_RL_UNROLL
    for (int j = 0; j < NR; ++j)
    {
      const __m256 bj = _mm256_broadcast_ss(b + j * bsn);
      SNAKE_RL_UNROLL
      for (int v = 0; v < MV; ++v)
        acc[v][j] = _mm256_fmadd_ps(av[v], bj, acc[v][j]);
    }
    b += bsk;
  }
  if constexpr (isTransposed(S))
  {
    SNAKE_RL_UNROLL
    for (int v = 0; v < MV; ++v)
    {
      const Index rows = Partial && v == MV - 1 ? last : kLanes;
      SNAKE_RL_UNROLL
      for (int c0 = 0; c0 < NR; c0 += kLanes)
      {
        constexpr int kMaxCols = NR < kLanes ? NR : kLanes;
        const int cols = NR - c0 < kMaxCols ? NR - c0 : kMaxCols;
        __m256 r[kLanes];
        SNAKE_RL_UNROLL
        for (int j = 0; j < kLanes; ++j)
          r[j] = j < cols ? acc[v][c0 + j] : _mm256_setzero_ps();
        transpose8(r);  // r[l] = row 8 v + l of the block, columns c0.. (cols valid)
        // Destination rows are this block's columns: the first `scaled` of them get the derivative.
        const __m256i apply_i = laneMask(imin(out.scaled - c0, cols));
        const __m256 apply = _mm256_castsi256_ps(apply_i);
        for (Index l = 0; l < rows; ++l)
        {
          __m256 value = r[l];
          if constexpr (Deriv)
            value =
                timesDerivative<A>(value, _mm256_maskload_ps(out.y + (kLanes * v + l) * out.ldy + c0, apply_i), apply);
          storeFirst(out.c + (kLanes * v + l) * out.ldc + c0, value, cols);
        }
      }
    }
  }
  else
  {
    SNAKE_RL_UNROLL
    for (int j = 0; j < NR; ++j)
    {
      SNAKE_RL_UNROLL
      for (int v = 0; v < MV; ++v)
      {
        float* cp = out.c + j * out.ldc + kLanes * v;
        const bool partial = Partial && v == MV - 1;
        __m256 value;
        if constexpr (S == Store::Accumulate)
        {
          value = _mm256_add_ps(partial ? _mm256_maskload_ps(cp, mask) : _mm256_loadu_ps(cp), acc[v][j]);
        }
        else if constexpr (Deriv)
        {
          // Destination rows of this vector that get the derivative (within its valid rows).
          const Index left = imin(out.scaled - kLanes * v, partial ? last : kLanes);
          const __m256i apply_i = laneMask(left);
          const __m256 y = _mm256_maskload_ps(out.y + j * out.ldy + kLanes * v, apply_i);
          value = timesDerivative<A>(acc[v][j], y, _mm256_castsi256_ps(apply_i));
        }
        else
        {
          value = applyActivation<A>(acc[v][j]);
        }
        if (partial)
          storeFirst(cp, value, last);
        else
          _mm256_storeu_ps(cp, value);
      }
    }
  }
}

// `out` moved to column block j of C (row panel offsets are applied by gemm).
template <Store S>
inline Out atColumn(const Out& out, Index j)
{
  Out o = out;
  if constexpr (isTransposed(S))
  {
    o.c += j;  // column j of C is row j of the destination
    if (o.y != nullptr)
      o.y += j;
    o.scaled -= j;
  }
  else
  {
    o.c += j * out.ldc;
    if (o.y != nullptr)
      o.y += j * out.ldy;
  }
  return o;
}

// All columns of one row panel: blocks of NR columns, then the remainder in 4-, 2- and 1-column blocks. A
// 2-column block has too few independent FMA chains to hide the FMA latency, so a remainder of 2 after
// 6-column blocks is taken as two 4-column blocks instead (one 6-block fewer).
template <int MV, int NR, Store S, Act A, bool Deriv, bool Partial>
void rowPanel(Index cols, Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn, const Out& out,
              Index last)
{
  Index full = cols / NR;
  Index rem = cols % NR;
  if (NR == 6 && rem == 2 && full > 0)
  {
    --full;
    rem += NR;
  }
  Index j = 0;
  for (Index f = 0; f < full; ++f, j += NR)
    tile<MV, NR, S, A, Deriv, Partial>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), last);
  for (; NR > 4 && rem >= 4; rem -= 4, j += 4)
    tile<MV, 4, S, A, Deriv, Partial>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), last);
  if (rem >= 2)
  {
    tile<MV, 2, S, A, Deriv, Partial>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), last);
    rem -= 2;
    j += 2;
  }
  if (rem > 0)
    tile<MV, 1, S, A, Deriv, Partial>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), last);
}

// `out` moved to row panel i of C.
template <Store S>
inline Out atRow(const Out& out, Index i)
{
  Out o = out;
  if (o.bias != nullptr)
    o.bias += i;
  if constexpr (isTransposed(S))
  {
    o.c += i * out.ldc;  // row i of C is column i of the destination
    if (o.y != nullptr)
      o.y += i * out.ldy;
  }
  else
  {
    o.c += i;
    if (o.y != nullptr)
      o.y += i;
    o.scaled -= i;
  }
  return o;
}

// C (rows x cols) over row panels of 16 (2 vectors x 6 columns), then a remainder panel: 9-15 rows as a
// partial 16-row panel, 1-8 rows as one vector x 12 columns.
template <Store S, Act A, bool Deriv = false>
void gemm(Index rows, Index cols, Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn,
          const Out& out)
{
  if (rows <= 0 || cols <= 0)
    return;
  Index i = 0;
  for (; i + 16 <= rows; i += 16)
    rowPanel<2, 6, S, A, Deriv, false>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), kLanes);
  const Index rest = rows - i;
  if (rest > 8)
    rowPanel<2, 6, S, A, Deriv, true>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), rest - 8);
  else if (rest == 8)
    rowPanel<1, 12, S, A, Deriv, false>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), kLanes);
  else if (rest > 0)
    rowPanel<1, 12, S, A, Deriv, true>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), rest);
}

// dst (cols x rows, ldd) = src^T, src (rows x cols, lds), through 8 x 8 register blocks with partial edges.
void transpose(const float* src, Index rows, Index cols, Index lds, float* dst, Index ldd)
{
  for (Index i0 = 0; i0 < rows; i0 += kLanes)
  {
    const Index ri = imin(kLanes, rows - i0);
    const __m256i row_mask = laneMask(ri);
    for (Index j0 = 0; j0 < cols; j0 += kLanes)
    {
      const Index cj = imin(kLanes, cols - j0);
      __m256 r[kLanes];
      // r[j] = column j0 + j of the block (rows i0..i0+ri), which transposes into row j of dst's block.
      for (int j = 0; j < kLanes; ++j)
        r[j] = j < cj ? (ri == kLanes ? _mm256_loadu_ps(src + i0 + (j0 + j) * lds)
                                      : _mm256_maskload_ps(src + i0 + (j0 + j) * lds, row_mask))
                      : _mm256_setzero_ps();
      transpose8(r);
      for (Index l = 0; l < ri; ++l)
        storeFirst(dst + j0 + (i0 + l) * ldd, r[l], cj);
    }
  }
}

void denseForward(ConstView<float> w, const float* b, ConstView<float> x, View<float> y, Act act)
{
  // y (out x batch) = act(b + w x): A = w (out x in), B(k, n) = x[k + n * ldx].
  const Out out{y.data, y.ld, b, nullptr, 0, 0};
  switch (act)
  {
    case Act::Identity:
      gemm<Store::Overwrite, Act::Identity>(w.rows, x.cols, w.cols, w.data, w.ld, x.data, 1, x.ld, out);
      break;
    case Act::Relu:
      gemm<Store::Overwrite, Act::Relu>(w.rows, x.cols, w.cols, w.data, w.ld, x.data, 1, x.ld, out);
      break;
    case Act::Tanh:
      gemm<Store::Overwrite, Act::Tanh>(w.rows, x.cols, w.cols, w.data, w.ld, x.data, 1, x.ld, out);
      break;
  }
}

void weightGrad(ConstView<float> delta, ConstView<float> x, View<float> dw)
{
  if (delta.rows >= kLanes)
  {
    // dw (out x in) += delta x^T: A = delta (out x batch), B(k = sample, n = input) = x[n + k * ldx].
    gemm<Store::Accumulate, Act::Identity>(delta.rows, x.rows, delta.cols, delta.data, delta.ld, x.data, x.ld, 1,
                                           Out{dw.data, dw.ld, nullptr, nullptr, 0, 0});
    return;
  }
  // A narrow output layer would fill a fraction of each vector; vectorize over the inputs instead:
  // dw^T (in x out) = x delta^T, A = x (in x batch), B(k = sample, n = output) = delta[n + k * ld], into a
  // scratch block that is then added transposed (for one output row stored contiguously the layouts coincide).
  const Index in = x.rows;
  const Index out = delta.rows;
  if (out == 1 && dw.ld == 1)
  {
    gemm<Store::Accumulate, Act::Identity>(in, 1, delta.cols, x.data, x.ld, delta.data, delta.ld, 1,
                                           Out{dw.data, in, nullptr, nullptr, 0, 0});
    return;
  }
  float* buf = scratch(in * out);  // (in x out)
  gemm<Store::Overwrite, Act::Identity>(in, out, delta.cols, x.data, x.ld, delta.data, delta.ld, 1,
                                        Out{buf, in, nullptr, nullptr, 0, 0});
  for (Index i = 0; i < in; ++i)
    for (Index o = 0; o < out; ++o)
      dw.data[o + i * dw.ld] += buf[i + o * in];
}

template <Act A>
void inputGrad(ConstView<float> w, ConstView<float> delta, View<float> dx, ConstView<float> y)
{
  constexpr bool kDeriv = A != Act::Identity;
  const Index batch = delta.cols;
  const Index out = delta.rows;
  if (out < kLanes)
  {
    // Few outputs (K small): dx (in x batch) = (w^T) delta directly, with w^T (in x out) transposed once
    // (at most 7 x in elements). A = w^T, B(k = output, n = sample) = delta[k + n * ld].
    float* wt = scratch(w.cols * out);
    transpose(w.data, out, w.cols, w.ld, wt, w.cols);
    gemm<Store::Overwrite, A, kDeriv>(w.cols, batch, out, wt, w.cols, delta.data, 1, delta.ld,
                                      Out{dx.data, dx.ld, nullptr, y.data, y.ld, y.rows});
    return;
  }
  // dx = w^T delta, computed as dx^T (batch x in) = delta^T w so the kernel again streams contiguous
  // columns (of delta^T) and broadcasts w; the result block is transposed in registers on its way to dx.
  float* dt = scratch(batch * out);
  transpose(delta.data, out, batch, delta.ld, dt, batch);
  // A = delta^T (batch x out, lda = batch), B(k = output, n = input) = w[k + n * ldw].
  gemm<Store::Transposed, A, kDeriv>(batch, w.cols, out, dt, batch, w.data, 1, w.ld,
                                     Out{dx.data, dx.ld, nullptr, y.data, y.ld, y.rows});
}

void denseInputGrad(ConstView<float> w, ConstView<float> delta, View<float> dx, Act act, ConstView<float> y)
{
  switch (act)
  {
    case Act::Identity:
      inputGrad<Act::Identity>(w, delta, dx, y);
      break;
    case Act::Relu:
      inputGrad<Act::Relu>(w, delta, dx, y);
      break;
    case Act::Tanh:
      inputGrad<Act::Tanh>(w, delta, dx, y);
      break;
  }
}

// Adam in one pass that reads p, g, m, v once and writes p, m, v once (it is bound by L2 bandwidth); sqrt and
// division stay exact IEEE operations. The tail (< 8) goes through masked loads and stores.
void adamStep(float* p, const float* g, float* m, float* v, Index n, const AdamScalars& s)
{
  const __m256 vb1 = _mm256_set1_ps(s.b1);
  const __m256 vb2 = _mm256_set1_ps(s.b2);
  const __m256 vc1 = _mm256_set1_ps(s.c1);
  const __m256 vc2 = _mm256_set1_ps(s.c2);
  const __m256 vstep = _mm256_set1_ps(s.step);
  const __m256 vinv = _mm256_set1_ps(s.inv_sqrt_bc2);
  const __m256 veps = _mm256_set1_ps(s.eps);
  auto update = [&](__m256 pi, __m256 gi, __m256 mi, __m256 vi, __m256* po, __m256* mo, __m256* vo)
  {
    *mo = _mm256_fmadd_ps(vb1, mi, _mm256_mul_ps(vc1, gi));
    *vo = _mm256_fmadd_ps(vb2, vi, _mm256_mul_ps(vc2, _mm256_mul_ps(gi, gi)));
    const __m256 denom = _mm256_fmadd_ps(_mm256_sqrt_ps(*vo), vinv, veps);
    *po = _mm256_sub_ps(pi, _mm256_div_ps(_mm256_mul_ps(vstep, *mo), denom));
  };
  Index i = 0;
  for (; i + kLanes <= n; i += kLanes)
  {
    __m256 po, mo, vo;
    update(_mm256_loadu_ps(p + i), _mm256_loadu_ps(g + i), _mm256_loadu_ps(m + i), _mm256_loadu_ps(v + i), &po, &mo,
           &vo);
    _mm256_storeu_ps(m + i, mo);
    _mm256_storeu_ps(v + i, vo);
    _mm256_storeu_ps(p + i, po);
  }
  if (i < n)
  {
    const __m256i k = laneMask(n - i);
    __m256 po, mo, vo;
    update(_mm256_maskload_ps(p + i, k), _mm256_maskload_ps(g + i, k), _mm256_maskload_ps(m + i, k),
           _mm256_maskload_ps(v + i, k), &po, &mo, &vo);
    _mm256_maskstore_ps(m + i, k, mo);
    _mm256_maskstore_ps(v + i, k, vo);
    _mm256_maskstore_ps(p + i, k, po);
  }
}

// Rows of a forward layer below which kernels.cpp uses Eigen: a layer of fewer than 8 outputs would fill a
// fraction of each vector.
constexpr Kernels kAvx2{"avx2", kLanes, denseForward, weightGrad, denseInputGrad, adamStep};
}  // namespace

const Kernels* avx2Kernels()
{
  return &kAvx2;
}

}  // namespace simd
}  // namespace detail
}  // namespace nn
}  // namespace snake_rl

#else  // not an x86-64 target: no AVX2 path

const snake_rl::nn::detail::simd::Kernels* snake_rl::nn::detail::simd::avx2Kernels()
{
  return nullptr;
}

#endif
