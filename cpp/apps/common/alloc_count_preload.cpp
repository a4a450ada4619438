// LD_PRELOAD library for the daemons' tests: interposes the glibc malloc family
// (operator new of libstdc++ allocates through malloc, so C++ allocations are
// seen too) and counts allocations per thread. It exports
// softarm_thread_allocation_count(), which the daemons' AllocationProbe
// finds with dlsym. Not installed; tests only.
#include <cstddef>
#include <cstdint>

namespace {

__attribute__((tls_model("initial-exec"))) thread_local uint64_t t_allocations = 0;

}  // namespace

extern "C" {

void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);

__attribute__((visibility("default"))) uint64_t softarm_thread_allocation_count() {
  return t_allocations;
}

__attribute__((visibility("default"))) void* malloc(std::size_t size) {
  ++t_allocations;
  return __libc_malloc(size);
}

__attribute__((visibility("default"))) void* calloc(std::size_t count, std::size_t size) {
  ++t_allocations;
  return __libc_calloc(count, size);
}

__attribute__((visibility("default"))) void* realloc(void* p, std::size_t size) {
  ++t_allocations;
  return __libc_realloc(p, size);
}

__attribute__((visibility("default"))) void free(void* p) { __libc_free(p); }

__attribute__((visibility("default"))) void* memalign(std::size_t alignment, std::size_t size) {
  ++t_allocations;
  return __libc_memalign(alignment, size);
}

__attribute__((visibility("default"))) void* aligned_alloc(std::size_t alignment, std::size_t size) {
  ++t_allocations;
  return __libc_memalign(alignment, size);
}

__attribute__((visibility("default"))) int posix_memalign(void** out, std::size_t alignment,
                                                          std::size_t size) {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return 22;  // EINVAL
  ++t_allocations;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}

}  // extern "C"
