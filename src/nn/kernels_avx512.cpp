// Hand-written AVX-512 float kernels for the dense layers at the sizes this package trains (hidden widths of
// 20 to a few hundred, batches of 1 to a few hundred). At these sizes Eigen's general GEMM spends much of
// its time packing operands and reaches about 55% of the FMA peak (200 x 200 x 32, measured); these kernels
// skip packing and keep a (48 x 8) or (32 x 12) block of the result in 24 zmm registers while streaming one
// operand column by column and broadcasting the other, which reaches about 90%. The rest rides along in the
// same pass: bias and activation in the forward store, and in dX's store the register transpose back to
// (in x batch) and the previous layer's activation derivative. dW accumulates (+=) like every gradient.
// Built only when the compiler targets AVX-512 (-march=native on such a CPU); kernels.cpp falls back to
// Eigen otherwise.
// GCC 12 reports the _mm512_undefined_* placeholders inside its own intrinsics as uninitialized when they
// are inlined here (GCC bug 105593); the warning says nothing about this file. Before any include, because
// the warning is attributed to the intrinsics' header lines.
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include "kernels_avx512.h"

#if SNAKE_RL_NN_HAVE_AVX512

#include <immintrin.h>

#include <Eigen/Core>

#include <algorithm>
#include <vector>

namespace snake_rl
{
namespace nn
{
namespace detail
{
namespace avx512
{
namespace
{
#define SNAKE_RL_UNROLL _Pragma("GCC unroll 16")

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

template <Activation Act>
inline __m512 applyActivation(__m512 x)
{
  if constexpr (Act == Activation::Relu)
    return _mm512_max_ps(x, _mm512_setzero_ps());
  else if constexpr (Act == Activation::Tanh)
    return Eigen::internal::ptanh<Eigen::internal::Packet16f>(x);  // the same tanh as Eigen's .tanh()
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
template <Activation Act>
inline __m512 timesDerivative(__m512 g, __m512 y, __mmask16 apply)
{
  if constexpr (Act == Activation::Relu)
    return _mm512_maskz_mov_ps(static_cast<__mmask16>(~apply | _mm512_cmp_ps_mask(y, _mm512_setzero_ps(), _CMP_GT_OQ)),
                               g);
  else if constexpr (Act == Activation::Tanh)
    return _mm512_mask_mul_ps(g, apply, g, _mm512_fnmadd_ps(y, y, _mm512_set1_ps(1.0f)));
  else
    return g;
}

// One register block of C: rows [0, 16 MV) (the last vector masked by `mask`), columns [0, NR).
//   C(m, n) (+)= sum_k A(m, k) B(k, n),  A column-major (lda),  B(k, n) = b[k * bsk + n * bsn].
// Deriv = false: Overwrite stores act(C + bias); Deriv = true: Overwrite and Transposed store C * act'(y).
template <int MV, int NR, Store S, Activation Act, bool Deriv>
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
    const __mmask16 apply = out.scaled <= 0 ? __mmask16(0) : maskOf(std::min<Index>(out.scaled, NR));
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
          value = timesDerivative<Act>(value, _mm512_maskz_loadu_ps(apply, out.y + (16 * v + l) * out.ldy), apply);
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
          _mm512_mask_storeu_ps(cp, mm, timesDerivative<Act>(acc[v][j], y, apply));
        }
        else
        {
          _mm512_mask_storeu_ps(cp, mm, applyActivation<Act>(acc[v][j]));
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
template <int MV, int NR, Store S, Activation Act, bool Deriv>
void rowPanel(Index cols, Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn, const Out& out,
              __mmask16 mask)
{
  Index j = 0;
  for (; j + NR <= cols; j += NR)
    tile<MV, NR, S, Act, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
  for (; NR > 4 && j + 4 <= cols; j += 4)
    tile<MV, 4, S, Act, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
  if (j + 2 <= cols)
  {
    tile<MV, 2, S, Act, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
    j += 2;
  }
  if (j < cols)
    tile<MV, 1, S, Act, Deriv>(depth, a, lda, b + j * bsn, bsk, bsn, atColumn<S>(out, j), mask);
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
template <Store S, Activation Act, bool Deriv = false>
void gemm(Index rows, Index cols, Index depth, const float* a, Index lda, const float* b, Index bsk, Index bsn,
          const Out& out)
{
  if (rows <= 0 || cols <= 0)
    return;
  Index i = 0;
  for (; i + 48 <= rows; i += 48)
    rowPanel<3, 8, S, Act, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), 0xFFFF);
  const Index rest = rows - i;
  if (rest > 32)
    rowPanel<3, 8, S, Act, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), maskOf(rest - 32));
  else if (rest > 16)
    rowPanel<2, 12, S, Act, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), maskOf(rest - 16));
  else if (rest > 0)
    rowPanel<1, 12, S, Act, Deriv>(cols, depth, a + i, lda, b, bsk, bsn, atRow<S>(out, i), maskOf(rest));
}

// dst (cols x rows, ldd) = src^T, src (rows x cols, lds), through 16 x 16 register blocks with masked edges.
void transpose(const float* src, Index rows, Index cols, Index lds, float* dst, Index ldd)
{
  for (Index i0 = 0; i0 < rows; i0 += 16)
  {
    const Index ri = std::min<Index>(16, rows - i0);
    const __mmask16 row_mask = maskOf(ri);
    for (Index j0 = 0; j0 < cols; j0 += 16)
    {
      const Index cj = std::min<Index>(16, cols - j0);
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
}  // namespace

void denseForward(ConstView<float> w, const float* b, ConstView<float> x, View<float> y, Activation act)
{
  // y (out x batch) = act(b + w x): A = w (out x in), B(k, n) = x[k + n * ldx].
  const Out out{y.data, y.ld, b, nullptr, 0, 0};
  switch (act)
  {
    case Activation::Identity:
      gemm<Store::Overwrite, Activation::Identity>(w.rows, x.cols, w.cols, w.data, w.ld, x.data, 1, x.ld, out);
      break;
    case Activation::Relu:
      gemm<Store::Overwrite, Activation::Relu>(w.rows, x.cols, w.cols, w.data, w.ld, x.data, 1, x.ld, out);
      break;
    case Activation::Tanh:
      gemm<Store::Overwrite, Activation::Tanh>(w.rows, x.cols, w.cols, w.data, w.ld, x.data, 1, x.ld, out);
      break;
  }
}

void weightGrad(ConstView<float> delta, ConstView<float> x, View<float> dw)
{
  if (delta.rows >= 16)
  {
    // dw (out x in) += delta x^T: A = delta (out x batch), B(k = sample, n = input) = x[n + k * ldx].
    gemm<Store::Accumulate, Activation::Identity>(delta.rows, x.rows, delta.cols, delta.data, delta.ld, x.data, x.ld, 1,
                                                  Out{dw.data, dw.ld, nullptr, nullptr, 0, 0});
    return;
  }
  // A narrow output layer would fill a fraction of each vector; vectorize over the inputs instead:
  // dw^T (in x out) = x delta^T, A = x (in x batch), B(k = sample, n = output) = delta[n + k * ld], into a
  // scratch block that is then added transposed (for one output row the layouts coincide).
  const Index in = x.rows;
  const Index out = delta.rows;
  if (out == 1)
  {
    gemm<Store::Accumulate, Activation::Identity>(in, 1, delta.cols, x.data, x.ld, delta.data, delta.ld, 1,
                                                  Out{dw.data, in, nullptr, nullptr, 0, 0});
    return;
  }
  static thread_local std::vector<float> scratch;  // (in x out); grows to the largest layer seen, then stays
  if (scratch.size() < static_cast<size_t>(in * out))
    scratch.resize(static_cast<size_t>(in * out));
  gemm<Store::Overwrite, Activation::Identity>(in, out, delta.cols, x.data, x.ld, delta.data, delta.ld, 1,
                                               Out{scratch.data(), in, nullptr, nullptr, 0, 0});
  // At most 15 x in scalar adds; the register transpose would stall here on overlapping narrow masked stores.
  for (Index i = 0; i < in; ++i)
    for (Index o = 0; o < out; ++o)
      dw.data[o + i * dw.ld] += scratch[i + o * in];
}

namespace
{
template <Activation Act>
void inputGrad(ConstView<float> w, ConstView<float> delta, View<float> dx, ConstView<float> y)
{
  constexpr bool kDeriv = Act != Activation::Identity;
  const Index batch = delta.cols;
  const Index out = delta.rows;
  static thread_local std::vector<float> scratch;  // grows to the largest layer seen, then stays
  if (out < 16)
  {
    // Few outputs (K small): dx (in x batch) = (w^T) delta directly, with w^T (in x out) transposed once
    // (at most 15 x in elements). A = w^T, B(k = output, n = sample) = delta[k + n * ld].
    if (scratch.size() < static_cast<size_t>(w.cols * out))
      scratch.resize(static_cast<size_t>(w.cols * out));
    transpose(w.data, out, w.cols, w.ld, scratch.data(), w.cols);
    gemm<Store::Overwrite, Act, kDeriv>(w.cols, batch, out, scratch.data(), w.cols, delta.data, 1, delta.ld,
                                        Out{dx.data, dx.ld, nullptr, y.data, y.ld, y.rows});
    return;
  }
  // dx = w^T delta, computed as dx^T (batch x in) = delta^T w so the kernel again streams contiguous
  // columns (of delta^T) and broadcasts w; the result block is transposed in registers on its way to dx.
  if (scratch.size() < static_cast<size_t>(batch * out))
    scratch.resize(static_cast<size_t>(batch * out));
  transpose(delta.data, out, batch, delta.ld, scratch.data(), batch);
  // A = delta^T (batch x out, lda = batch), B(k = output, n = input) = w[k + n * ldw].
  gemm<Store::Transposed, Act, kDeriv>(batch, w.cols, out, scratch.data(), batch, w.data, 1, w.ld,
                                       Out{dx.data, dx.ld, nullptr, y.data, y.ld, y.rows});
}
}  // namespace

void denseInputGrad(ConstView<float> w, ConstView<float> delta, View<float> dx, Activation act, ConstView<float> y)
{
  switch (act)
  {
    case Activation::Identity:
      inputGrad<Activation::Identity>(w, delta, dx, y);
      break;
    case Activation::Relu:
      inputGrad<Activation::Relu>(w, delta, dx, y);
      break;
    case Activation::Tanh:
      inputGrad<Activation::Tanh>(w, delta, dx, y);
      break;
  }
}

}  // namespace avx512
}  // namespace detail
}  // namespace nn
}  // namespace snake_rl

#endif  // SNAKE_RL_NN_HAVE_AVX512
