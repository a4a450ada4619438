// The systemd notification protocol, without libsystemd: datagrams of
// "KEY=VALUE\n..." sent to the AF_UNIX socket named by $NOTIFY_SOCKET (a path,
// or '@' for a name in the abstract namespace). The watchdog interval comes
// from $WATCHDOG_USEC (honoured only when $WATCHDOG_PID is unset or ours);
// the daemons ping at half of it. Without $NOTIFY_SOCKET every call is a no-op.
//
// The socket and address are set up in the constructor; notify() is one
// non-blocking sendto() and never allocates, so the loop can call it.
#pragma once

#include <sys/socket.h>
#include <sys/un.h>

#include <cstdint>
#include <string>

namespace softarm::apps {

class SdNotifier {
 public:
  SdNotifier();  // reads the environment
  ~SdNotifier();
  SdNotifier(const SdNotifier&) = delete;
  SdNotifier& operator=(const SdNotifier&) = delete;

  bool enabled() const { return fd_ >= 0; }
  // Why notification is off although $NOTIFY_SOCKET is set ("" otherwise).
  const std::string& problem() const { return problem_; }

  // Sends `state` (e.g. "READY=1"); false if it could not be sent.
  bool notify(const char* state);

  // Half of $WATCHDOG_USEC in ns; 0 when systemd asked for no watchdog.
  int64_t watchdogIntervalNs() const { return watchdog_interval_ns_; }

  uint64_t failures() const { return failures_; }

 private:
  int fd_ = -1;
  sockaddr_un address_{};
  socklen_t address_length_ = 0;
  int64_t watchdog_interval_ns_ = 0;
  uint64_t failures_ = 0;
  std::string problem_;
};

}  // namespace softarm::apps
