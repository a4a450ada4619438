#include "event_log.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace softarm::plant_app {
namespace {

void putBigEndian(uint8_t* out, uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i, v >>= 8) out[i] = static_cast<uint8_t>(v & 0xFF);
}

}  // namespace

EventLogWriter::EventLogWriter(const std::string& path) : path_(path), file_(std::fopen(path.c_str(), "wb")) {
  if (file_ == nullptr) throw std::runtime_error(path + ": cannot create the LCM log: " + std::strerror(errno));
}

EventLogWriter::~EventLogWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void EventLogWriter::write(const std::string& channel, int64_t utime, const uint8_t* data, int size) {
  uint8_t header[28];
  putBigEndian(header, 0xEDA1DA01u, 4);
  putBigEndian(header + 4, static_cast<uint64_t>(next_event_++), 8);
  putBigEndian(header + 12, static_cast<uint64_t>(utime), 8);
  putBigEndian(header + 20, channel.size(), 4);
  putBigEndian(header + 24, static_cast<uint64_t>(size), 4);
  if (std::fwrite(header, 1, sizeof header, file_) != sizeof header ||
      std::fwrite(channel.data(), 1, channel.size(), file_) != channel.size() ||
      std::fwrite(data, 1, static_cast<size_t>(size), file_) != static_cast<size_t>(size)) {
    throw std::runtime_error(path_ + ": cannot write the LCM log");
  }
}

}  // namespace softarm::plant_app
