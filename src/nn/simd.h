// Run-time dispatch of the float kernels between the SIMD paths (include/snake_rl/nn/simd.h says how a path
// is chosen). The library is built for the x86-64 baseline (SSE2) unless SNAKE_RL_NATIVE is on; only
// kernels_avx2.cpp and kernels_avx512.cpp are compiled with AVX flags (CMakeLists.txt), and nothing of theirs
// runs unless the CPU (and the OS, which must save the wider registers) supports every feature their flags
// enable. Everything else, the generic path included, is Eigen compiled with the baseline flags.
//
// The rule for the two SIMD files (the reason this header and views.h include no Eigen and no standard
// header with inline code): an inline function or template instantiated in a file compiled with -mavx2 is
// emitted there with AVX instructions as a COMDAT (weak) symbol, and the linker keeps ONE copy of it for the
// whole library, possibly that one, which a baseline caller then runs on a CPU without AVX (SIGILL). So they
// include only <immintrin.h> (whose intrinsics are always inlined, never emitted) and these two headers, keep
// their helpers in anonymous namespaces, and export only the plain functions behind their Kernels table.
// scripts/check_portable.sh checks their object files for weak symbols and runs the tests on a CPU without AVX.
// Private to the nn layer.
#pragma once

#include "views.h"

namespace snake_rl
{
namespace nn
{
namespace detail
{
namespace simd
{
/// The activations, mirrored from snake_rl/nn/activation.h (which includes Eigen); kernels.cpp checks that the
/// values agree and converts.
enum class Act
{
  Identity = 0,
  Relu = 1,
  Tanh = 2,
};

/// One Adam step's scalars (adam.cpp): m = b1 m + c1 g, v = b2 v + c2 g^2, p -= step m / (sqrt(v) inv + eps).
struct AdamScalars
{
  float b1;
  float b2;
  float c1;
  float c2;
  float step;
  float inv_sqrt_bc2;
  float eps;
};

/// The float kernels of one SIMD path, with the semantics of kernels.h.
struct Kernels
{
  const char* name;  // "avx2", "avx512"
  /// denseForward of a layer with fewer outputs than this goes to Eigen (it would fill a fraction of each vector).
  Index min_forward_rows;
  /// y = act(w x + b).
  void (*dense_forward)(ConstView<float> w, const float* b, ConstView<float> x, View<float> y, Act act);
  /// dw += delta x^T (the bias gradient is left to the caller).
  void (*weight_grad)(ConstView<float> delta, ConstView<float> x, View<float> dw);
  /// dx = w^T delta, then the first y.rows rows of dx times act'(y).
  void (*input_grad)(ConstView<float> w, ConstView<float> delta, View<float> dx, Act act, ConstView<float> y);
  /// One Adam step over n parameters (the denormal flushing is the caller's).
  void (*adam_step)(float* p, const float* g, float* m, float* v, Index n, const AdamScalars& s);
};

/// The kernels each SIMD file provides, or nullptr where that file was not built with its flags (a non-x86
/// target). They say nothing about the CPU: active() does.
const Kernels* avx2Kernels();
const Kernels* avx512Kernels();

/// The kernels of the path in use, nullptr for the generic path (simd.cpp; chosen on the first call).
const Kernels* active();

/// A per-thread scratch buffer of at least n floats; it grows to the largest request and stays (no
/// allocation once warm). Defined in simd.cpp (baseline), so the SIMD files need no std::vector.
float* scratch(Index n);

}  // namespace simd
}  // namespace detail
}  // namespace nn
}  // namespace snake_rl
