// SIGINT / SIGTERM for the apps' loops: the handler only sets a flag, which
// the loop checks to stop cleanly (safe action, shut-down, exit 0). Without
// SA_RESTART, so a signal interrupts a sleep. For an LCM loop both signals
// stay blocked except inside its ppoll (the wait mask), so the flag is seen
// without races (a signal between the check and the wait would otherwise be
// lost until the next message).
#pragma once

#include <signal.h>

#include <csignal>

namespace softarm::apps {

namespace detail {
inline volatile std::sig_atomic_t* stop_flag = nullptr;
inline void raiseStopFlag(int) {
  if (stop_flag != nullptr) *stop_flag = 1;
}
}  // namespace detail

// From now on SIGINT and SIGTERM set *flag to 1, and do nothing else.
inline void setFlagOnStopSignals(volatile std::sig_atomic_t* flag) {
  detail::stop_flag = flag;
  struct sigaction action {};
  action.sa_handler = &detail::raiseStopFlag;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// Blocks SIGINT and SIGTERM; returns the mask to wait with (the previous
// mask with both unblocked).
inline sigset_t blockStopSignals() {
  sigset_t blocked, wait_mask;
  sigemptyset(&blocked);
  sigaddset(&blocked, SIGINT);
  sigaddset(&blocked, SIGTERM);
  sigprocmask(SIG_BLOCK, &blocked, &wait_mask);
  sigdelset(&wait_mask, SIGINT);
  sigdelset(&wait_mask, SIGTERM);
  return wait_mask;
}

}  // namespace softarm::apps
