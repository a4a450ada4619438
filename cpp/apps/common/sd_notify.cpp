#include "sd_notify.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace softarm::apps {
namespace {

// A positive decimal integer from the environment, or 0.
uint64_t envUnsigned(const char* name) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0') return 0;
  return v;
}

}  // namespace

SdNotifier::SdNotifier() {
  const char* socket_name = std::getenv("NOTIFY_SOCKET");
  if (socket_name == nullptr || *socket_name == '\0') return;
  const size_t length = std::strlen(socket_name);
  if ((socket_name[0] != '/' && socket_name[0] != '@') || length >= sizeof(address_.sun_path)) {
    problem_ = std::string("NOTIFY_SOCKET='") + socket_name +
               "' is neither an absolute path nor an '@' abstract name that fits sun_path";
    return;
  }
  address_.sun_family = AF_UNIX;
  std::memcpy(address_.sun_path, socket_name, length);
  if (socket_name[0] == '@') {
    // Abstract namespace: a leading NUL, and the length counts the name only.
    address_.sun_path[0] = '\0';
    address_length_ = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + length);
  } else {
    address_length_ = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + length + 1);
  }
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) {
    problem_ = std::string("socket(AF_UNIX, SOCK_DGRAM): ") + std::strerror(errno);
    return;
  }
  const uint64_t watchdog_usec = envUnsigned("WATCHDOG_USEC");
  const uint64_t watchdog_pid = envUnsigned("WATCHDOG_PID");
  if (watchdog_usec > 0 && (watchdog_pid == 0 || watchdog_pid == static_cast<uint64_t>(::getpid()))) {
    watchdog_interval_ns_ = static_cast<int64_t>(watchdog_usec) * 1000 / 2;
  }
}

SdNotifier::~SdNotifier() {
  if (fd_ >= 0) ::close(fd_);
}

bool SdNotifier::notify(const char* state) {
  if (fd_ < 0) return false;
  const ssize_t sent = ::sendto(fd_, state, std::strlen(state), MSG_NOSIGNAL | MSG_DONTWAIT,
                                reinterpret_cast<const sockaddr*>(&address_), address_length_);
  if (sent < 0) {
    ++failures_;
    return false;
  }
  return true;
}

}  // namespace softarm::apps
