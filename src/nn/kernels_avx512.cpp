// Hand-written AVX-512 float kernels for the dense layers at the sizes this package trains (hidden widths of
// 20 to a few hundred, batches of 1 to a few hundred). At these sizes Eigen's general GEMM spends much of
// its time packing operands and reaches about 55% of the FMA peak (200 x 200 x 32, measured); these kernels
// skip packing and keep a (48 x 8) or (32 x 12) block of the result in 24 zmm registers while streaming one
// operand column by column and broadcasting the other, which reaches about 90%. The rest rides along in the
// same pass: bias and activation in the forward store, and in dX's store the register transpose back to
// (in x batch) and the previous layer's activation derivative. dW accumulates (+=) like every gradient.
// Also Adam's fused step.
//
// This file alone is compiled with SNAKE_RL_AVX512_FLAGS (CMakeLists.txt) and runs only when simd.cpp found
// every one of those features on the CPU. It must not include Eigen or any standard header with inline code
// (simd.h says why): raw pointers and intrinsics only, helpers in anonymous namespaces.
// GCC 12 reports the _mm512_undefined_* placeholders inside its own intrinsics as uninitialized when they
// are inlined here (GCC bug 105593); the warning says nothing about this file. Before any include, because
// the warning is attributed to the intrinsics' header lines.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include "simd.h"

#if defined(__x86_64__)
#if !defined(__AVX512F__) || !defined(__AVX512DQ__) || !defined(__AVX512BW__) || !defined(__AVX512VL__) || \
    !defined(__AVX2__) || !defined(__FMA__)
#error "kernels_avx512.cpp needs its own compile options (SNAKE_RL_AVX512_FLAGS in CMakeLists.txt)"
#endif
#define SNAKE_RL_NN_BUILD_AVX512 1
#include <immintrin.h>
#else
#define SNAKE_RL_NN_BUILD_AVX512 0
#endif

#if SNAKE_RL_NN_BUILD_AVX512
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

inline Index imin(Index a, Index b)
{
  return a < b ? a : b;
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

inline __mmask16 maskOf(Index n)
{
  return n >= 16 ? __mmask16(0xFFFF) : __mmask16((1U << n) - 1U);
}

// Eigen's float tanh (generic_fast_tanh_float with its FMA clamp, Eigen 3.4): a 13/6 rational approximation on
// [-7.9988, 7.9988], x itself below 4e-4, NaN propagated; the same function as the generic path's .tanh().
inline __m512 tanh16(__m512 a)
{
  const __m512 x =
      _mm512_max_ps(_mm512_set1_ps(-7.99881172180175781f), _mm512_min_ps(_mm512_set1_ps(7.99881172180175781f), a));
  const __mmask16 tiny = _mm512_cmp_ps_mask(_mm512_abs_ps(a), _mm512_set1_ps(0.0004f), _CMP_LT_OQ);
  const __m512 x2 = _mm512_mul_ps(x, x);
  __m512 p = _mm512_fmadd_ps(x2, _mm512_set1_ps(-2.76076847742355e-16f), _mm512_set1_ps(2.00018790482477e-13f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(-8.60467152213735e-11f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(5.12229709037114e-08f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(1.48572235717979e-05f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(6.37261928875436e-04f));
  p = _mm512_fmadd_ps(x2, p, _mm512_set1_ps(4.89352455891786e-03f));
  p = _mm512_mul_ps(x, p);
  __m512 q = _mm512_fmadd_ps(x2, _mm512_set1_ps(1.19825839466702e-06f), _mm512_set1_ps(1.18534705686654e-04f));
  q = _mm512_fmadd_ps(x2, q, _mm512_set1_ps(2.26843463243900e-03f));
  q = _mm512_fmadd_ps(x2, q, _mm512_set1_ps(4.89352518554385e-03f));
  return _mm512_mask_blend_ps(tiny, _mm512_div_ps(p, q), x);
}

template <Act A>
inline __m512 applyActivation(__m512 x)
{
  if constexpr (A == Act::Relu)
    return _mm512_max_ps(x, _mm512_setzero_ps());
  else if constexpr (A == Act::Tanh)
    return tanh16(x);
  else
    return x;
}

// In place: r[i] holds row i of a 16 x 16 block on entry and column i on exit.
inline void transpose16(__m512 r[16])
{
  __m512 t[16];
  SNAKE_RL_UNROLL
  for (int i = 0; i < 8; ++i)
  {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  SNAKE_RL_UNROLL
  for (int i = 0; i < 4; ++i)
  {
    const __m512d a = _mm512_castps_pd(t[4 * i]);
    const __m512d b = _mm512_castps_pd(t[4 * i + 1]);
    const __m512d c = _mm512_castps_pd(t[4 * i + 2]);
    const __m512d d = _mm512_castps_pd(t[4 * i + 3]);
    r[4 * i] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, c));
    r[4 * i + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, c));
    r[4 * i + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(b, d));
    r[4 * i + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(b, d));
  }
  // r[4i + e], 128-bit lane L: rows 4i..4i+3 of column 4L + e.
  SNAKE_RL_UNROLL
  for (int i = 0; i < 2; ++i)
  {
    SNAKE_RL_UNROLL
    for (int e = 0; e < 4; ++e)
    {
      t[8 * i + e] = _mm512_shuffle_f32x4(r[8 * i + e], r[8 * i + 4 + e], 0x88);
      t[8 * i + 4 + e] = _mm512_shuffle_f32x4(r[8 * i + e], r[8 * i + 4 + e], 0xDD);
    }
  }
  // t[8i + e]: lanes (rows 8i..+3, col e), (rows 8i..+3, col 8+e), (rows 8i+4..+7, col e), (rows 8i+4.., col 8+e);
  // t[8i + 4 + e]: the same for columns 4+e and 12+e.
  SNAKE_RL_UNROLL
  for (int e = 0; e < 4; ++e)
  {
    r[e] = _mm512_shuffle_f32x4(t[e], t[8 + e], 0x88);
    r[8 + e] = _mm512_shuffle_f32x4(t[e], t[8 + e], 0xDD);
    r[4 + e] = _mm512_shuffle_f32x4(t[4 + e], t[12 + e], 0x88);
    r[12 + e] = _mm512_shuffle_f32x4(t[4 + e], t[12 + e], 0xDD);
  }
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

// g * act'(y) where `apply` is set, g elsewhere (the side-input rows of a layer have no activation).
template <Act A>
inline __m512 timesDerivative(__m512 g, __m512 y, __mmask16 apply)
{
  if constexpr (A == Act::Relu)
    return _mm512_maskz_mov_ps(static_cast<__mmask16>(~apply | _mm512_cmp_ps_mask(y, _mm512_setzero_ps(), _CMP_GT_OQ)),
                               g);
  else if constexpr (A == Act::Tanh)
    return _mm512_mask_mul_ps(g, apply, g, _mm512_fnmadd_ps(y, y, _mm512_set1_ps(1.0f)));
  else
    return g;
}

// One register block of C: rows [0, 16 MV) (the last vector masked by `mask`), columns [0, NR).
//   C(m, n) (+)= sum_k A(m, k) B(k, n),  A column-major (lda),  B(k, n) = b[k * bsk + n * bsn].
// Deriv = false: Overwrite stores act(C + bias); Deriv = true: Overwrite and Transposed store C * act'(y).
template <int MV, int NR, Store S, Act A, bool Deriv>
inline void tile(Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn, const Out& out,
                 __mmask16 mask)
{
  __m512 acc[MV][NR];
  SNAKE_RL_UNROLL
  for (int v = 0; v < MV; ++v)
  {
    __m512 init = _mm512_setzero_ps();
    if (S == Store::Overwrite && out.bias != nullptr)
      init = v == MV - 1 ? _mm512_maskz_loadu_ps(mask, out.bias + 16 * v) : _mm512_loadu_ps(out.bias + 16 * v);
    SNAKE_RL_UNROLL
    for (int j = 0; j < NR; ++j)
      acc[v][j] = init;
  }
  for (Index k = 0; k < depth; ++k)
  {
    __m512 av[MV];
    SNAKE_RL_UNROLL
    for (int v = 0; v < MV; ++v)
      av[v] = v == MV - 1 ? _mm512_maskz_loadu_ps(mask, a + 16 * v) : _mm512_loadu_ps(a + 16 * v);
    a += lda;
    SNAKE_RL_UNROLL
    for (int j = 0; j < NR; ++j)
    {
      const __m512 bj = _mm512_set1_ps(b[j * bsn]);
      SNAKE_RL_UNROLL
      for (int v = 0; v < MV; ++v)
        acc[v][j] = _mm512_fmadd_ps(av[v], bj, acc[v][j]);
    }
    b += bsk;
  }
  if constexpr (isTransposed(S))
  {
    const __mmask16 cols = maskOf(NR);
    // Destination rows are this block's columns: the first `scaled` of them get the derivative.
    const __mmask16 apply = out.scaled <= 0 ? __mmask16(0) : maskOf(imin(out.scaled, NR));
    SNAKE_RL_UNROLL
    for (int v = 0; v < MV; ++v)
    {
      __m512 r[16];
      SNAKE_RL_UNROLL
      for (int j = 0; j < 16; ++j)
        r[j] = j < NR ? acc[v][j] : _mm512_setzero_ps();
      transpose16(r);  // r[l] = row 16 v + l of the block, columns 0..15 (NR valid)
      const int rows = v == MV - 1 ? __builtin_popcount(mask) : 16;
      for (int l = 0; l < rows; ++l)
      {
        __m512 value = r[l];
        if constexpr (Deriv)
          value = timesDerivative<A>(value, _mm512_maskz_loadu_ps(apply, out.y + (16 * v + l) * out.ldy), apply);
        _mm512_mask_storeu_ps(out.c + (16 * v + l) * out.ldc, cols, value);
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
        float* cp = out.c + j * out.ldc + 16 * v;
        const __mmask16 mm = v == MV - 1 ? mask : __mmask16(0xFFFF);
        if constexpr (S == Store::Accumulate)
        {
          _mm512_mask_storeu_ps(cp, mm, _mm512_add_ps(_mm512_maskz_loadu_ps(mm, cp), acc[v][j]));
        }
        else if constexpr (Deriv)
        {
          const Index left = out.scaled - 16 * v;  // destination rows of this vector that get the derivative
          const __mmask16 apply = left <= 0 ? __mmask16(0) : static_cast<__mmask16>(maskOf(left) & mm);
          const __m512 y = _mm512_maskz_loadu_ps(apply, out.y + j * out.ldy + 16 * v);
          _mm512_mask_storeu_ps(cp, mm, timesDerivative<A>(acc[v][j], y, apply));
        }
        else
        {
          _mm512_mask_storeu_ps(cp, mm, applyActivation<A>(acc[v][j]));
        }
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

// All columns of one row panel: blocks of NR columns, then the remainder (< NR) in 4-, 2- and 1-column blocks.
template <int MV, int NR, Store S, Act A, bool Deriv>
void rowPanel(Index cols, Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn, const Out& out,
              __mmask16 mask)
{
  Index j = 0;
  for (; j + NR <= cols; j += NR)
    tile<MV, NR, S, A, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
  for (; NR > 4 && j + 4 <= cols; j += 4)
    tile<MV, 4, S, A, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
  if (j + 2 <= cols)
  {
    tile<MV, 2, S, A, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
    j += 2;
  }
  if (j < cols)
    tile<MV, 1, S, A, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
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

// C (rows x cols) over row panels of 48, then a 32-, 16- or masked remainder panel. Each panel's A block
// (48 x depth) stays in L1 while all column blocks pass over it.
template <Store S, Act A, bool Deriv = false>
void gemm(Index rows, Index cols, Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn,
          const Out& out)
{
  if (rows <= 0 || cols <= 0)
    return;
  Index i = 0;
  for (; i + 48 <= rows; i += 48)
    rowPanel<3, 8, S, A, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), 0xFFFF);
  const Index rest = rows - i;
  if (rest > 32)
    rowPanel<3, 8, S, A, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), maskOf(rest - 32));
  else if (rest > 16)
    rowPanel<2, 12, S, A, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), maskOf(rest - 16));
  else if (rest > 0)
    rowPanel<1, 12, S, A, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), maskOf(rest));
}

// dst (cols x rows, ldd) = src^T, src (rows x cols, lds), through 16 x 16 register blocks with masked edges.
void transpose(const float* src, Index rows, Index cols, Index lds, float* dst, Index ldd)
{
  for (Index i0 = 0; i0 < rows; i0 += 16)
  {
    const Index ri = imin(16, rows - i0);
    const __mmask16 row_mask = maskOf(ri);
    for (Index j0 = 0; j0 < cols; j0 += 16)
    {
      const Index cj = imin(16, cols - j0);
      __m512 r[16];
      // r[j] = column j0 + j of the block (rows i0..i0+ri), which transposes into row j of dst's block.
      for (int j = 0; j < 16; ++j)
        r[j] = j < cj ? _mm512_maskz_loadu_ps(row_mask, src + i0 + (j0 + j) * lds) : _mm512_setzero_ps();
      transpose16(r);
      const __mmask16 col_mask = maskOf(cj);
      for (Index l = 0; l < ri; ++l)
        _mm512_mask_storeu_ps(dst + j0 + (i0 + l) * ldd, col_mask, r[l]);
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
  if (delta.rows >= 16)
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
  // At most 15 x in scalar adds; the register transpose would stall here on overlapping narrow masked stores.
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
  if (out < 16)
  {
    // Few outputs (K small): dx (in x batch) = (w^T) delta directly, with w^T (in x out) transposed once
    // (at most 15 x in elements). A = w^T, B(k = output, n = sample) = delta[k + n * ld].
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

// Adam is bound by L2 bandwidth (7 streams of n floats), so one pass that reads p, g, m, v once and writes
// p, m, v once; sqrt and division stay exact IEEE operations.
void adamStep(float* p, const float* g, float* m, float* v, Index n, const AdamScalars& s)
{
  const __m512 vb1 = _mm512_set1_ps(s.b1);
  const __m512 vb2 = _mm512_set1_ps(s.b2);
  const __m512 vc1 = _mm512_set1_ps(s.c1);
  const __m512 vc2 = _mm512_set1_ps(s.c2);
  const __m512 vstep = _mm512_set1_ps(s.step);
  const __m512 vinv = _mm512_set1_ps(s.inv_sqrt_bc2);
  const __m512 veps = _mm512_set1_ps(s.eps);
  for (Index i = 0; i < n; i += 16)
  {
    const __mmask16 k = maskOf(n - i);
    const __m512 gi = _mm512_maskz_loadu_ps(k, g + i);
    const __m512 mi = _mm512_fmadd_ps(vb1, _mm512_maskz_loadu_ps(k, m + i), _mm512_mul_ps(vc1, gi));
    const __m512 vi = _mm512_fmadd_ps(vb2, _mm512_maskz_loadu_ps(k, v + i), _mm512_mul_ps(vc2, _mm512_mul_ps(gi, gi)));
    const __m512 denom = _mm512_fmadd_ps(_mm512_sqrt_ps(vi), vinv, veps);
    const __m512 pi = _mm512_sub_ps(_mm512_maskz_loadu_ps(k, p + i), _mm512_div_ps(_mm512_mul_ps(vstep, mi), denom));
    _mm512_mask_storeu_ps(m + i, k, mi);
    _mm512_mask_storeu_ps(v + i, k, vi);
    _mm512_mask_storeu_ps(p + i, k, pi);
  }
}

// Rows of a forward layer below which kernels.cpp uses Eigen: a layer of fewer than 16 outputs would fill a
// fraction of each vector.
constexpr Kernels kAvx512{"avx512", 16, denseForward, weightGrad, denseInputGrad, adamStep};
}  // namespace

const Kernels* avx512Kernels()
{
  return &kAvx512;
}

}  // namespace simd
}  // namespace detail
}  // namespace nn
}  // namespace snake_rl

#else  // not an x86-64 target: no AVX-512 path

const snake_rl::nn::detail::simd::Kernels* snake_rl::nn::detail::simd::avx512Kernels()
{
  return nullptr;
}

#endif
