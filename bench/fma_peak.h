// The FMA peak of one SIMD path, for nn_vs_libtorch's percentage of peak: blocks of independent float FMA
// chains in the path's own instruction set. Like the library's kernels, the AVX2 and AVX-512 blocks are
// compiled per file with their own flags (fma_peak_avx2.cpp, fma_peak_avx512.cpp; CMakeLists.txt) and run only
// on the path the library chose at run time (nn::simdPath()), so the benchmark binary stays portable too.
#pragma once

namespace fma_peak
{
struct Kernel
{
  const char* isa;  // what the block runs, for the report
  int lanes;        // floats per vector
  int chains;       // independent accumulators
  /// `iterations` iterations of `chains` independent multiply-adds on `lanes`-wide vectors; returns their sum
  /// (keep it observable).
  float (*run)(long iterations);
};

/// nullptr where the file was not built with its flags (a non-x86-64 target).
const Kernel* avx2();
const Kernel* avx512();

}  // namespace fma_peak
