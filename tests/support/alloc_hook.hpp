// Allocation counters for the allocation-freedom tests: include FIRST (before any Eigen
// header) in exactly one source file of a test executable.
//
// Three independent hooks: Eigen's own (EIGEN_RUNTIME_NO_MALLOC with
// set_is_malloc_allowed(false); its check is an eigen_assert, which NDEBUG would compile out,
// so eigen_assert is routed to a counter here), replaced global operator new/delete, and,
// unless the build uses AddressSanitizer (which owns malloc), malloc/calloc/realloc/free
// interposed and forwarded to glibc's __libc_* entry points.
#pragma once

// Before any Eigen header.
#define EIGEN_RUNTIME_NO_MALLOC

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <new>

namespace alloc_hook {
inline std::atomic<unsigned long> eigen_failures{0};  // failed eigen_assert (malloc while forbidden)
inline std::atomic<unsigned long> news{0};            // global operator new, all forms
inline std::atomic<unsigned long> deletes{0};         // global operator delete of non-null, all forms
inline std::atomic<unsigned long> mallocs{0};         // malloc, calloc, realloc (interposed)
inline std::atomic<unsigned long> frees{0};           // free of non-null (interposed)
inline bool quiet = false;                             // set by the positive controls
inline void eigen_assert_failed(const char* expr, const char* file, int line) {
  ++eigen_failures;
  if (!quiet) std::fprintf(stderr, "eigen_assert failed: %s (%s:%d)\n", expr, file, line);
}
}  // namespace alloc_hook

#define eigen_assert(x)                                                        \
  do {                                                                         \
    if (!(x)) ::alloc_hook::eigen_assert_failed(#x, __FILE__, __LINE__);       \
  } while (false)

// ---- is malloc ours to interpose? ------------------------------------------------------
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define GIMBAL_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define GIMBAL_TEST_ASAN 1
#endif
#endif
#if !defined(GIMBAL_TEST_ASAN) && defined(__GLIBC__)
#define GIMBAL_TEST_MALLOC_HOOK 1
#endif

#ifdef GIMBAL_TEST_MALLOC_HOOK
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) noexcept {
  ++alloc_hook::mallocs;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) noexcept {
  ++alloc_hook::mallocs;
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) noexcept {
  ++alloc_hook::mallocs;
  return __libc_realloc(p, n);
}
void free(void* p) noexcept {
  if (p) ++alloc_hook::frees;
  __libc_free(p);
}
}
#endif

// ---- global operator new / delete ------------------------------------------------------
namespace alloc_hook {
inline void* allocate(std::size_t n) {
  ++news;
  return std::malloc(n ? n : 1);
}
inline void* allocate_aligned(std::size_t n, std::align_val_t a) {
  ++news;
  void* p = nullptr;
  const std::size_t al = std::max(static_cast<std::size_t>(a), sizeof(void*));
  return posix_memalign(&p, al, n ? n : 1) == 0 ? p : nullptr;
}
inline void release(void* p) {
  if (p) ++deletes;
  std::free(p);
}
}  // namespace alloc_hook

void* operator new(std::size_t n) {
  if (void* p = alloc_hook::allocate(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = alloc_hook::allocate(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return alloc_hook::allocate(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return alloc_hook::allocate(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  if (void* p = alloc_hook::allocate_aligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  if (void* p = alloc_hook::allocate_aligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return alloc_hook::allocate_aligned(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return alloc_hook::allocate_aligned(n, a);
}
void operator delete(void* p) noexcept { alloc_hook::release(p); }
void operator delete[](void* p) noexcept { alloc_hook::release(p); }
void operator delete(void* p, std::size_t) noexcept { alloc_hook::release(p); }
void operator delete[](void* p, std::size_t) noexcept { alloc_hook::release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { alloc_hook::release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { alloc_hook::release(p); }
void operator delete(void* p, std::align_val_t) noexcept { alloc_hook::release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { alloc_hook::release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { alloc_hook::release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { alloc_hook::release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { alloc_hook::release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { alloc_hook::release(p); }

