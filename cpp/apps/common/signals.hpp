// SIGINT / SIGTERM for the apps' LCM loops: the handler only sets a flag, and
// both signals stay blocked except inside the loop's ppoll (the wait mask), so
// the flag is seen without races (a signal between the check and the wait
// would otherwise be lost until the next message).
#pragma once

#include <signal.h>

namespace softarm::apps {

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
