#include "realtime_setup.hpp"

#include <dirent.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cstdlib>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace softarm::daemon {
namespace {

// Touches `bytes` of stack below the caller so the pages the loop will use are
// mapped (and, after mlockall, locked) before the first tick.
__attribute__((noinline)) void prefaultStack() {
  constexpr size_t kBytes = 256 * 1024;
  unsigned char stack[kBytes];
  std::memset(stack, 0, kBytes);
  asm volatile("" : : "r"(stack) : "memory");  // the stores must happen
}

// The process's other threads (LCM's receive thread: it takes each datagram
// off the socket and queues it for the loop) at the loop's policy, so a frame
// the kernel has received is queued by the time the loop's tick drains, even
// with every core busy. sched_setscheduler acts on one thread only; threads
// made later inherit it from the loop's thread.
void setOtherThreads(const sched_param& param) {
  DIR* tasks = ::opendir("/proc/self/task");
  if (tasks == nullptr) return;
  while (const dirent* e = ::readdir(tasks)) {
    const long tid = std::strtol(e->d_name, nullptr, 10);
    if (tid > 0) ::sched_setscheduler(static_cast<pid_t>(tid), SCHED_FIFO, &param);
  }
  ::closedir(tasks);
}

}  // namespace

RealtimeResult applyRealtime(std::optional<int> fifo_priority, bool lock_memory) {
  RealtimeResult r;
  if (lock_memory) {
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      r.locked = true;
      prefaultStack();
    } else {
      const int err = errno;
      rlimit limit{};
      ::getrlimit(RLIMIT_MEMLOCK, &limit);
      std::fprintf(stderr,
                   "softarm-controller: warning: --lock-memory: mlockall failed (%s; RLIMIT_MEMLOCK "
                   "%llu bytes): running with pageable memory\n",
                   std::strerror(err), static_cast<unsigned long long>(limit.rlim_cur));
    }
  }
  if (fifo_priority) {
    sched_param param{};
    param.sched_priority = *fifo_priority;
    if (::sched_setscheduler(0, SCHED_FIFO, &param) == 0) {
      r.fifo = true;
      setOtherThreads(param);
    } else {
      const int err = errno;
      rlimit limit{};
      ::getrlimit(RLIMIT_RTPRIO, &limit);
      std::fprintf(stderr,
                   "softarm-controller: warning: --rt-priority %d: SCHED_FIFO not permitted (%s; "
                   "RLIMIT_RTPRIO %llu): running under the normal scheduler\n",
                   *fifo_priority, std::strerror(err), static_cast<unsigned long long>(limit.rlim_cur));
    }
  }
  return r;
}

}  // namespace softarm::daemon
