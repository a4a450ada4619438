// Where the plant's messages go: published on LCM (sim and wall modes) and/or
// written to an LCM log file (--log, with the lcm C++ LogFile), plus the
// ground truth as CSV (--csv). Channels are <prefix><NAME>.
#pragma once

#include <cstdint>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "softarm/plant/plant.hpp"

namespace softarm::plant_app {

enum class Channel { kMocap, kContact, kValveCmd, kPlantState, kSimClock, kRecorderAck, kCount };

class MessageSink {
 public:
  // lcm may be null (offline); empty paths disable the log / CSV. Throws
  // std::runtime_error when a file cannot be created.
  MessageSink(const std::string& prefix, lcm::LCM* lcm, const std::string& log_path,
              const std::string& csv_path, int n);
  ~MessageSink();
  MessageSink(const MessageSink&) = delete;
  MessageSink& operator=(const MessageSink&) = delete;

  const std::string& channel(Channel c) const { return channels_[static_cast<int>(c)]; }

  // Encodes once; publishes (if LCM and `publish`) and logs (if a log and
  // `log`) with log timestamp `log_utime`. Re-sends of an unanswered clock are
  // transport, not simulation: published, not logged (the log stays the same
  // whatever the machine's load).
  template <class Message>
  void send(Channel c, const Message& msg, int64_t log_utime, bool publish = true, bool log = true) {
    const int size = msg.getEncodedSize();
    if (static_cast<int>(buffer_.size()) < size) buffer_.resize(static_cast<size_t>(size));
    if (msg.encode(buffer_.data(), 0, size) != size) {
      throw std::runtime_error("cannot encode a message for " + channel(c));
    }
    deliver(c, size, log_utime, publish, log);
  }

  // One CSV row of ground truth.
  void csvRow(const plant::PlantTruth& truth);
  void flush();

 private:
  void deliver(Channel c, int size, int64_t log_utime, bool publish, bool log);

  std::string channels_[static_cast<int>(Channel::kCount)];
  lcm::LCM* lcm_;
  std::unique_ptr<lcm::LogFile> log_;
  std::FILE* csv_ = nullptr;
  std::vector<uint8_t> buffer_;
};

}  // namespace softarm::plant_app
