// Which SIMD path the float networks run on, chosen at run time. The library is compiled for the x86-64
// baseline (no -march flag unless the build opts in with -DSNAKE_RL_NATIVE=ON), so one binary runs on any
// x86-64 CPU; the float dense-layer kernels and Adam come in three versions:
//   "avx512"  AVX-512 F/DQ/BW/VL + AVX2 + FMA, 16-wide (kernels_avx512.cpp)
//   "avx2"    AVX2 + FMA, 8-wide (kernels_avx2.cpp)
//   "generic" Eigen compiled with the build's flags (SSE2 on x86-64 by default, NEON on aarch64)
// double always runs on the generic path (the gradient checks).
//
// On first use the best path is picked that this build has and the CPU supports: every instruction-set
// extension that path's compiler flags enable must be reported by CPUID, and the OS must save the wider
// registers (XCR0; both are what GCC's __builtin_cpu_supports checks). The environment variable
// SNAKE_RL_SIMD=generic|avx2|avx512 (or auto) overrides the choice, read once, on that first use. Asking for a
// path this CPU or build lacks is not fatal: a message on stderr says so and the best available path runs
// instead (so a job script that sets SNAKE_RL_SIMD=avx512 still runs on an older machine); an unknown name
// likewise falls back to auto. simdPath() tells which path actually runs.
#pragma once

#include <string>
#include <vector>

namespace snake_rl
{
namespace nn
{
/// The path the float kernels run on now: "avx512", "avx2" or "generic".
const char* simdPath();

/// Switches every float kernel to `path` ("generic", "avx2", "avx512", or "auto" for the best available) and
/// returns true; returns false and changes nothing if the path is unknown, not built or not supported by this
/// CPU. For tests and benchmarks; not meant to be called while another thread runs a network (it is safe, but
/// that thread's pass may mix paths).
bool setSimdPath(const std::string& path);

/// Whether setSimdPath(path) would succeed.
bool simdPathSupported(const std::string& path);

/// The paths this build and CPU support, "generic" first, the best last.
std::vector<std::string> supportedSimdPaths();

}  // namespace nn
}  // namespace snake_rl
