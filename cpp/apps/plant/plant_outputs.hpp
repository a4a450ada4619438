// Where the plant's messages go: published on LCM (sim and wall modes) and/or
// written to an LCM log file (--log, loop/event_log.hpp), plus the
// ground truth as CSV (--csv). Channels are <prefix><NAME>.
//
// With a sim link (softarm-plant --sim-link-fd, common/sim_link.hpp) the
// messages the controller acts on (clock, mocap, contact) go to it over the
// link at once, and every message's LCM publish waits for flushBus(), which
// the sim loop calls once the tick's clock is out: it hands the tick's
// messages to a BusPublisher thread (bus_publisher.hpp), so the bus gets the
// same messages in the same order while the controller ticks and the plant
// integrates.
#pragma once

#include <cstdint>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <vector>

#include "bus_publisher.hpp"
#include "common/sim_link.hpp"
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

  // Sends the controller's channels over `link` from now on (not owned), the
  // bus's share through the publisher thread. Null: no link any more — what
  // is held or queued is published first (returns once it is out), and later
  // messages are published at once again.
  void attachLink(apps::SimLink* link);
  // Hands what the link mode held back to the bus. Throws std::runtime_error
  // if LCM refused a message.
  void flushBus();
  // False once a send on the link failed (the controller closed its end):
  // linkError() says why.
  bool linkGood() const { return link_error_.empty(); }
  const std::string& linkError() const { return link_error_; }

 protected:
  void deliver(Channel c, const uint8_t* data, int size, int64_t log_utime, bool publish, bool log) override;

 private:
  void publish(const std::string& name, const uint8_t* data, int size);

  lcm::LCM* lcm_;
  apps::SimLink* link_ = nullptr;
  std::string link_error_;
  BusPublisher::Batch held_;  // link mode: this tick's messages for the bus, in order
  std::unique_ptr<BusPublisher> publisher_;
  std::unique_ptr<EventLogWriter> log_;
  std::FILE* csv_ = nullptr;
};

}  // namespace softarm::plant_app
