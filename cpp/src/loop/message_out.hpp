// Where the plant's messages go, as encoded LCM payloads on <prefix><NAME>:
// softarm-plant's MessageSink publishes them on LCM and writes its log
// (apps/plant/plant_outputs.hpp); the in-process closed loop hands them to
// the Controller's side and to its log (closed_loop.hpp). Both encode each
// message here, once, with the generated code.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "softarm/plant/plant.hpp"

namespace softarm::plant_app {

enum class Channel { kMocap, kContact, kValveCmd, kPlantState, kSimClock, kRecorderAck, kCount };

class MessageOut {
 public:
  explicit MessageOut(const std::string& prefix);
  virtual ~MessageOut() = default;
  MessageOut(const MessageOut&) = delete;
  MessageOut& operator=(const MessageOut&) = delete;

  const std::string& channel(Channel c) const { return channels_[static_cast<int>(c)]; }

  // Encodes once; delivers for publishing (if `publish`) and for the log (if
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
    deliver(c, buffer_.data(), size, log_utime, publish, log);
  }

  // One row of ground truth (the CSV of softarm-plant --csv; nothing by default).
  virtual void csvRow(const plant::PlantTruth&) {}

 protected:
  virtual void deliver(Channel c, const uint8_t* data, int size, int64_t log_utime, bool publish, bool log) = 0;

 private:
  std::string channels_[static_cast<int>(Channel::kCount)];
  std::vector<uint8_t> buffer_;
};

}  // namespace softarm::plant_app
