#include "bus_publisher.hpp"

#include <stdexcept>
#include <utility>

namespace softarm::plant_app {

BusPublisher::BusPublisher(lcm::LCM& lcm) : lcm_(lcm), thread_([this] { run(); }) {}

BusPublisher::~BusPublisher() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  work_.notify_one();
  thread_.join();
}

void BusPublisher::throwIfFailed() {
  if (!error_.empty()) throw std::runtime_error(error_);
}

void BusPublisher::post(Batch& batch) {
  if (batch.count == 0) return;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return queue_.size() < kMaxQueued || !error_.empty(); });
    throwIfFailed();
    queue_.push_back(std::move(batch));
    if (free_.empty()) {
      batch = Batch{};
    } else {
      batch = std::move(free_.back());
      free_.pop_back();
    }
    batch.count = 0;
  }
  work_.notify_one();
}

void BusPublisher::drain() {
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [this] { return (queue_.empty() && !busy_) || !error_.empty(); });
  throwIfFailed();
}

void BusPublisher::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    work_.wait(lock, [this] { return !queue_.empty() || stop_; });
    if (queue_.empty()) return;  // stopping, everything out
    Batch batch = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    lock.unlock();
    std::string failed;
    for (size_t i = 0; i < batch.count && failed.empty(); ++i) {
      const Message& m = batch.messages[i];
      if (lcm_.publish(*m.channel, m.bytes.data(), static_cast<unsigned>(m.bytes.size())) != 0) {
        failed = "cannot publish on " + *m.channel;
      }
    }
    lock.lock();
    busy_ = false;
    if (!failed.empty() && error_.empty()) error_ = failed;
    free_.push_back(std::move(batch));
    done_.notify_all();
  }
}

}  // namespace softarm::plant_app
