// The sim lockstep's direct links: softarm-plant to softarm-controller (both
// --clock sim --sim-link-fd N) and softarm-recorder to softarm-plant
// (--ack-link-fd / --recorder-link-fd). Each is one end of a SOCK_SEQPACKET
// Unix socket pair that whoever starts them made (the harness), carrying the
// messages the other side acts on — the plant's clock, mocap and contact, the
// daemon's valve command, the recorder's acks — as <channel>\0<LCM payload>,
// the same bytes as on the bus.
//
// Why: a tick of the lockstep is a round trip, and over LCM's udpm transport a
// round trip costs four wake-ups (each side's receive thread, then its main
// thread through a pipe) and reaches every member of the multicast group; a
// ping-pong of two processes measured 61 µs per round trip on the 2-core VM
// of docs/BENCHMARKS.md against 23 µs over this socket pair. Everything still
// goes on the bus too (after the link, while the other side works): the log,
// lcm-spy and every other listener see the same messages as without the link.
//
// The pair is ordered and reliable, so nothing on it is lost or reordered;
// the peer's exit shows as the end of the stream. Nothing allocates after
// construction.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace softarm::apps {

class SimLink {
 public:
  // The largest frame (channel, NUL, payload) either side sends or takes: a
  // sim clock carries its tick's tasks (the daemon takes up to 256 KiB of
  // them); the socket's send buffer is raised to hold it.
  static constexpr size_t kMaxFrame = 256 * 1024 + 256;

  // Takes `fd` (closed by the destructor). Throws std::invalid_argument naming
  // the option and what is wrong when it is not an open SOCK_SEQPACKET Unix socket.
  explicit SimLink(int fd, const std::string& option = "--sim-link-fd");
  ~SimLink();
  SimLink(const SimLink&) = delete;
  SimLink& operator=(const SimLink&) = delete;

  int fileno() const { return fd_; }

  // Sends one frame; blocks only while the peer's receive queue is full.
  // False if the peer is gone (or another send error: errorText()).
  bool send(const std::string& channel, const void* data, size_t size);

  enum class Receive { kMessage, kNone, kClosed, kTruncated, kFailed };
  // Takes one frame without blocking. kMessage: channel() and data()/size()
  // hold it until the next call. kNone: nothing queued. kClosed: the peer
  // closed its end (every later call says so too). kTruncated: a frame
  // larger than kMaxFrame, or without a channel, was dropped.
  Receive receive();
  const char* channel() const { return channel_; }
  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

  // The last send or receive error (strerror), for messages.
  const std::string& errorText() const { return error_; }
  // The last failed send found the peer's end closed (EPIPE, ECONNRESET).
  bool peerClosed() const { return peer_closed_ || closed_; }

 private:
  int fd_;
  std::vector<uint8_t> in_;
  const char* channel_ = nullptr;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
  bool closed_ = false, peer_closed_ = false;
  std::string error_;
};

// The link of an optional `option` FD on a command line: null without one;
// throws as the constructor when the descriptor is not a link.
std::unique_ptr<SimLink> openSimLink(const std::optional<int>& fd, const std::string& option);

}  // namespace softarm::apps
