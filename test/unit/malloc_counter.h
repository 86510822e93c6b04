// Counts heap allocations in a test executable by interposing malloc, calloc and realloc (glibc only;
// operator new and Eigen's aligned allocator both end in malloc). Include it from exactly one source file
// of an executable, inside `#if defined(__GLIBC__)`; set g_counting around the code under test and read
// g_allocations.
#pragma once

#include <cstddef>

// glibc's own entry points (reserved names, on purpose).
// NOLINTBEGIN(bugprone-reserved-identifier,readability-identifier-naming)
extern "C" void* __libc_malloc(size_t size);
extern "C" void* __libc_calloc(size_t count, size_t size);
extern "C" void* __libc_realloc(void* ptr, size_t size);
// NOLINTEND(bugprone-reserved-identifier,readability-identifier-naming)

namespace
{
bool g_counting = false;
long g_allocations = 0;
}  // namespace

extern "C" void* malloc(size_t size)
{
  if (g_counting)
    ++g_allocations;
  return __libc_malloc(size);
}

extern "C" void* calloc(size_t count, size_t size)
{
  if (g_counting)
    ++g_allocations;
  return __libc_calloc(count, size);
}

extern "C" void* realloc(void* ptr, size_t size)
{
  if (g_counting)
    ++g_allocations;
  return __libc_realloc(ptr, size);
}
