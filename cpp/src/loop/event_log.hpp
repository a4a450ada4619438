// An LCM log file written event by event (the format of lcm's eventlog, which
// lcm-logplayer, lcm-spy and the Python EventLog read: per event the sync
// word 0xEDA1DA01, the event number from 0, the timestamp [µs], the channel's
// and the payload's lengths, big-endian, then channel and payload). Written
// here rather than through liblcm's so the in-process closed loop, linked
// into the Python module beside the PyPI lcm runtime, needs no liblcm of its
// own; softarm-plant writes its log with it too (one writer, one format).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

namespace softarm::plant_app {

class EventLogWriter {
 public:
  // std::runtime_error naming the path when it cannot be created.
  explicit EventLogWriter(const std::string& path);
  ~EventLogWriter();
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  // std::runtime_error if it cannot be written.
  void write(const std::string& channel, int64_t utime, const uint8_t* data, int size);

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  int64_t next_event_ = 0;
};

}  // namespace softarm::plant_app
