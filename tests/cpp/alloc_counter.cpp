// The replacement allocation functions behind alloc_counter.hpp. Linked into
// the test binary once; every allocation of the process goes through here and
// is counted for the thread that makes it.
#include "alloc_counter.hpp"

#include <cstddef>
#include <cstdlib>
#include <new>

namespace {

// Initial-exec TLS of trivially constructible counters: reading them never
// allocates, so they are safe inside malloc itself.
__attribute__((tls_model("initial-exec"))) thread_local uint64_t t_allocations = 0;
__attribute__((tls_model("initial-exec"))) thread_local uint64_t t_deallocations = 0;
__attribute__((tls_model("initial-exec"))) thread_local uint64_t t_bytes = 0;

inline void noteAllocation(std::size_t size) {
  ++t_allocations;
  t_bytes += size;
}

inline void noteDeallocation(void* p) {
  if (p != nullptr) ++t_deallocations;
}

}  // namespace

#if defined(__GLIBC__)
// glibc's allocator under its internal names: the interposed malloc family
// below forwards to them.
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);
}

namespace {
inline void* rawMalloc(std::size_t size) { return __libc_malloc(size); }
inline void* rawAligned(std::size_t alignment, std::size_t size) {
  return __libc_memalign(alignment, size);
}
inline void rawFree(void* p) { __libc_free(p); }
}  // namespace

extern "C" {

void* malloc(std::size_t size) noexcept {
  noteAllocation(size);
  return __libc_malloc(size);
}

void* calloc(std::size_t count, std::size_t size) noexcept {
  noteAllocation(count * size);
  return __libc_calloc(count, size);
}

void* realloc(void* p, std::size_t size) noexcept {
  noteAllocation(size);
  return __libc_realloc(p, size);
}

void free(void* p) noexcept {
  noteDeallocation(p);
  __libc_free(p);
}

void* memalign(std::size_t alignment, std::size_t size) noexcept {
  noteAllocation(size);
  return __libc_memalign(alignment, size);
}

void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  noteAllocation(size);
  return __libc_memalign(alignment, size);
}

int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return 22;  // EINVAL
  noteAllocation(size);
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}

}  // extern "C"

#else
// Elsewhere only operator new/delete are replaced (malloc is not interposed).
namespace {
inline void* rawMalloc(std::size_t size) { return std::malloc(size); }
inline void* rawAligned(std::size_t alignment, std::size_t size) {
  return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
}
inline void rawFree(void* p) { std::free(p); }
}  // namespace
#endif

namespace {

void* newImpl(std::size_t size, std::size_t alignment, bool nothrow) {
  if (size == 0) size = 1;
  for (;;) {
    void* p = alignment > alignof(std::max_align_t) ? rawAligned(alignment, size) : rawMalloc(size);
    if (p != nullptr) {
      noteAllocation(size);
      return p;
    }
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) {
      if (nothrow) return nullptr;
      throw std::bad_alloc();
    }
    handler();
  }
}

void deleteImpl(void* p) {
  noteDeallocation(p);
  rawFree(p);
}

}  // namespace

void* operator new(std::size_t size) { return newImpl(size, 0, false); }
void* operator new[](std::size_t size) { return newImpl(size, 0, false); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return newImpl(size, 0, true);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return newImpl(size, 0, true);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t a) {
  return newImpl(size, static_cast<std::size_t>(a), false);
}
void* operator new[](std::size_t size, std::align_val_t a) {
  return newImpl(size, static_cast<std::size_t>(a), false);
}
void* operator new(std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return newImpl(size, static_cast<std::size_t>(a), true);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return newImpl(size, static_cast<std::size_t>(a), true);
  } catch (...) {
    return nullptr;
  }
}

void operator delete(void* p) noexcept { deleteImpl(p); }
void operator delete[](void* p) noexcept { deleteImpl(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { deleteImpl(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { deleteImpl(p); }
void operator delete(void* p, std::size_t) noexcept { deleteImpl(p); }
void operator delete[](void* p, std::size_t) noexcept { deleteImpl(p); }
void operator delete(void* p, std::align_val_t) noexcept { deleteImpl(p); }
void operator delete[](void* p, std::align_val_t) noexcept { deleteImpl(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { deleteImpl(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { deleteImpl(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { deleteImpl(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  deleteImpl(p);
}

namespace softarm::testing {

AllocationStats threadAllocationStats() {
  AllocationStats s;
  s.allocations = t_allocations;
  s.deallocations = t_deallocations;
  s.bytes = t_bytes;
  return s;
}

}  // namespace softarm::testing
