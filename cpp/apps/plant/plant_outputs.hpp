// Where the plant's messages go: published on LCM (sim and wall modes) and/or
// written to an LCM log file (--log, loop/event_log.hpp), plus the
// ground truth as CSV (--csv). Channels are <prefix><NAME>.
#pragma once

#include <cstdint>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>

#include "event_log.hpp"
#include "message_out.hpp"
#include "softarm/plant/plant.hpp"

namespace softarm::plant_app {

class MessageSink : public MessageOut {
 public:
  // lcm may be null (offline); empty paths disable the log / CSV. Throws
  // std::runtime_error when a file cannot be created.
  MessageSink(const std::string& prefix, lcm::LCM* lcm, const std::string& log_path,
              const std::string& csv_path, int n);
  ~MessageSink() override;

  // One CSV row of ground truth.
  void csvRow(const plant::PlantTruth& truth) override;
  void flush();

 protected:
  void deliver(Channel c, const uint8_t* data, int size, int64_t log_utime, bool publish, bool log) override;

 private:
  lcm::LCM* lcm_;
  std::unique_ptr<EventLogWriter> log_;
  std::FILE* csv_ = nullptr;
};

}  // namespace softarm::plant_app
