#include "sim_link.hpp"

#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace softarm::apps {

SimLink::SimLink(int fd, const std::string& option) : fd_(fd), in_(kMaxFrame) {
  int type = 0, domain = 0;
  socklen_t len = sizeof type;
  const std::string what = option + " " + std::to_string(fd);
  if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 && errno == EBADF) {
    throw std::invalid_argument(what + ": not an open file descriptor (the parent must pass it on)");
  }
  len = sizeof domain;
  if (getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &len) != 0 || domain != AF_UNIX ||
      type != SOCK_SEQPACKET) {
    throw std::invalid_argument(what + ": not a SOCK_SEQPACKET Unix socket (one end of a socketpair)");
  }
  // A frame must fit the send buffer whole; root may exceed net.core.wmem_max.
  const int want = static_cast<int>(2 * kMaxFrame);
  if (setsockopt(fd, SOL_SOCKET, SO_SNDBUFFORCE, &want, sizeof want) != 0) {
    setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &want, sizeof want);
  }
}

SimLink::~SimLink() { ::close(fd_); }

std::unique_ptr<SimLink> openSimLink(const std::optional<int>& fd, const std::string& option) {
  return fd ? std::make_unique<SimLink>(*fd, option) : nullptr;
}

bool SimLink::send(const std::string& channel, const void* data, size_t size) {
  iovec parts[2] = {{const_cast<char*>(channel.c_str()), channel.size() + 1},
                    {const_cast<void*>(data), size}};
  msghdr m{};
  m.msg_iov = parts;
  m.msg_iovlen = 2;
  for (;;) {
    const ssize_t sent = ::sendmsg(fd_, &m, MSG_NOSIGNAL);
    if (sent >= 0) return true;
    if (errno == EINTR) continue;
    peer_closed_ = errno == EPIPE || errno == ECONNRESET;
    error_ = errno == EMSGSIZE ? "a frame of " + std::to_string(channel.size() + 1 + size) +
                                     " bytes on " + channel + " is larger than the link's send buffer"
                               : std::strerror(errno);
    return false;
  }
}

SimLink::Receive SimLink::receive() {
  if (closed_) return Receive::kClosed;
  iovec part{in_.data(), in_.size()};
  msghdr m{};
  m.msg_iov = &part;
  m.msg_iovlen = 1;
  const ssize_t got = ::recvmsg(fd_, &m, MSG_DONTWAIT);
  if (got < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return Receive::kNone;
    if (errno == ECONNRESET) {  // the peer closed with our frames unread: its end all the same
      closed_ = true;
      return Receive::kClosed;
    }
    error_ = std::strerror(errno);
    return Receive::kFailed;
  }
  if (got == 0) {  // SOCK_SEQPACKET: a zero-length read is the peer's close
    closed_ = true;
    return Receive::kClosed;
  }
  if (m.msg_flags & MSG_TRUNC) return Receive::kTruncated;
  const auto* end = static_cast<const uint8_t*>(std::memchr(in_.data(), '\0', static_cast<size_t>(got)));
  if (end == nullptr) return Receive::kTruncated;
  channel_ = reinterpret_cast<const char*>(in_.data());
  data_ = end + 1;
  size_ = static_cast<size_t>(in_.data() + got - data_);
  return Receive::kMessage;
}

}  // namespace softarm::apps
