// softarm-plant's bus publisher thread (cpp/apps/plant/bus_publisher.hpp) on
// LCM's in-process memq:// provider: every message of every batch reaches the
// bus once, in the order posted, also past the queue bound; drain() returns
// only once they are all out; the destructor publishes what is still queued.
#include "plant/bus_publisher.hpp"

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>

#include <string>
#include <vector>

namespace {

using softarm::plant_app::BusPublisher;

struct Heard {
  std::vector<std::string> channels;
  std::vector<std::vector<uint8_t>> payloads;
  void handle(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    channels.push_back(channel);
    const auto* p = static_cast<const uint8_t*>(rbuf->data);
    payloads.emplace_back(p, p + rbuf->data_size);
  }
};

void handleAll(lcm::LCM& lcm) {
  while (lcm.handleTimeout(0) > 0) {
  }
}

const std::string kA = "SOFTARM_CONTACT", kB = "SOFTARM_PLANT_STATE";

void fill(BusPublisher::Batch& batch, int tick) {
  for (int i = 0; i <= tick % 3; ++i) {  // 1 to 3 messages a tick
    BusPublisher::Message& m = batch.next();
    m.channel = i % 2 ? &kB : &kA;
    m.bytes.assign(static_cast<size_t>(8 + tick % 50), static_cast<uint8_t>(tick));
    m.bytes[0] = static_cast<uint8_t>(i);
  }
}

TEST(BusPublisher, EveryMessageOnceInOrderPastTheQueueBound) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  Heard heard;
  lcm.subscribe(".*", &Heard::handle, &heard);
  std::vector<std::string> channels;
  std::vector<std::vector<uint8_t>> payloads;
  {
    BusPublisher publisher(lcm);
    BusPublisher::Batch batch;
    const int ticks = static_cast<int>(3 * BusPublisher::kMaxQueued);
    for (int k = 0; k < ticks; ++k) {
      fill(batch, k);
      for (size_t i = 0; i < batch.count; ++i) {
        channels.push_back(*batch.messages[i].channel);
        payloads.push_back(batch.messages[i].bytes);
      }
      publisher.post(batch);
      ASSERT_EQ(batch.count, 0u);  // handed over; the buffers come back recycled
    }
    publisher.drain();
  }
  handleAll(lcm);
  EXPECT_EQ(heard.channels, channels);
  EXPECT_EQ(heard.payloads, payloads);
}

TEST(BusPublisher, TheDestructorPublishesWhatIsStillQueued) {
  lcm::LCM lcm("memq://");
  Heard heard;
  lcm.subscribe(".*", &Heard::handle, &heard);
  size_t posted = 0;
  {
    BusPublisher publisher(lcm);
    BusPublisher::Batch batch;
    for (int k = 0; k < 100; ++k) {
      fill(batch, k);
      posted += batch.count;
      publisher.post(batch);
    }
  }  // no drain()
  handleAll(lcm);
  EXPECT_EQ(heard.channels.size(), posted);
}

TEST(BusPublisher, AnEmptyBatchIsNothing) {
  lcm::LCM lcm("memq://");
  Heard heard;
  lcm.subscribe(".*", &Heard::handle, &heard);
  BusPublisher publisher(lcm);
  BusPublisher::Batch batch;
  publisher.post(batch);
  publisher.drain();
  handleAll(lcm);
  EXPECT_TRUE(heard.channels.empty());
}

}  // namespace
