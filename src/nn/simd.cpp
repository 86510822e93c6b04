// The SIMD path: CPU detection, the SNAKE_RL_SIMD override, the switch for tests, the scratch buffer of the
// SIMD kernel files. Compiled with the baseline flags like everything but kernels_avx2.cpp / kernels_avx512.cpp.
#include "snake_rl/nn/simd.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "simd.h"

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
enum class Path
{
  Generic,
  Avx2,
  Avx512,
};

const char* pathName(Path p)
{
  switch (p)
  {
    case Path::Avx512:
      return "avx512";
    case Path::Avx2:
      return "avx2";
    case Path::Generic:
      break;
  }
  return "generic";
}

bool parsePath(const std::string& s, Path* p)
{
  if (s == "generic")
    *p = Path::Generic;
  else if (s == "avx2")
    *p = Path::Avx2;
  else if (s == "avx512")
    *p = Path::Avx512;
  else
    return false;
  return true;
}

// Every feature the file's compiler flags enable (CMakeLists.txt: SNAKE_RL_AVX2_FLAGS, SNAKE_RL_AVX512_FLAGS).
// GCC's and Clang's __builtin_cpu_supports report AVX and AVX-512 features only when the OS has enabled their
// register state in XCR0 (OSXSAVE + xgetbv), so a kernel that hides the wider registers disables the path.
bool cpuHasAvx2()
{
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx") && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

bool cpuHasAvx512()
{
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  return cpuHasAvx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
#else
  return false;
#endif
}

// The kernels of `p` if this build has them and the CPU runs them; nullptr otherwise (and for Generic).
const Kernels* kernelsOf(Path p)
{
  switch (p)
  {
    case Path::Avx512:
      return cpuHasAvx512() ? avx512Kernels() : nullptr;
    case Path::Avx2:
      return cpuHasAvx2() ? avx2Kernels() : nullptr;
    case Path::Generic:
      break;
  }
  return nullptr;
}

bool supported(Path p)
{
  return p == Path::Generic || kernelsOf(p) != nullptr;
}

Path best()
{
  if (supported(Path::Avx512))
    return Path::Avx512;
  if (supported(Path::Avx2))
    return Path::Avx2;
  return Path::Generic;
}

std::atomic<const Kernels*> g_active{nullptr};

void use(Path p)
{
  g_active.store(kernelsOf(p), std::memory_order_relaxed);
}

// The first choice: SNAKE_RL_SIMD, else the best path.
bool initialize()
{
  const char* env = std::getenv("SNAKE_RL_SIMD");
  const std::string requested = env != nullptr ? env : "";
  Path p = best();
  if (!requested.empty() && requested != "auto")
  {
    Path want = Path::Generic;
    if (!parsePath(requested, &want))
      std::fprintf(stderr,
                   "snake_rl: SNAKE_RL_SIMD=%s is not one of generic, avx2, avx512, auto; using the best path "
                   "available, %s\n",
                   requested.c_str(), pathName(p));
    else if (!supported(want))
      std::fprintf(stderr, "snake_rl: SNAKE_RL_SIMD=%s, but this %s; using the best path available, %s\n",
                   requested.c_str(),
                   (want == Path::Avx512 ? avx512Kernels() : avx2Kernels()) == nullptr
                       ? "build has no such kernels (not an x86-64 target)"
                       : "CPU (or OS) does not support every instruction set the path needs",
                   pathName(p));
    else
      p = want;
  }
  use(p);
  return true;
}

void ensureInitialized()
{
  static const bool kInitialized = initialize();
  (void)kInitialized;
}
}  // namespace

const Kernels* active()
{
  ensureInitialized();
  return g_active.load(std::memory_order_relaxed);
}

float* scratch(Index n)
{
  static thread_local std::vector<float> buffer;
  if (buffer.size() < static_cast<size_t>(n))
    buffer.resize(static_cast<size_t>(n));
  return buffer.data();
}

}  // namespace simd
}  // namespace detail

const char* simdPath()
{
  const detail::simd::Kernels* k = detail::simd::active();
  return k != nullptr ? k->name : "generic";
}

bool simdPathSupported(const std::string& path)
{
  using namespace detail::simd;
  if (path == "auto")
    return true;
  Path p = Path::Generic;
  return parsePath(path, &p) && supported(p);
}

bool setSimdPath(const std::string& path)
{
  using namespace detail::simd;
  ensureInitialized();  // so a later first use does not apply SNAKE_RL_SIMD over this choice
  Path p = Path::Generic;
  if (path == "auto")
    p = best();
  else if (!parsePath(path, &p) || !supported(p))
    return false;
  use(p);
  return true;
}

std::vector<std::string> supportedSimdPaths()
{
  using namespace detail::simd;
  std::vector<std::string> paths;
  for (const Path p : {Path::Generic, Path::Avx2, Path::Avx512})
    if (supported(p))
      paths.emplace_back(pathName(p));
  return paths;
}

}  // namespace nn
}  // namespace snake_rl
