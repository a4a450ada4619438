// An in-process Modbus TCP server for the bridge's tests: libmodbus' own
// server API on 127.0.0.1 (an ephemeral port, or a given one to restart on),
// one client at a time, in a thread. It records every request as it arrived
// (function code, address, values), answers from a register map covering
// every address, and can misbehave on demand: answer with an exception, answer
// late, or close the connection. `on_request` runs after each request, under
// the server's lock, to play a terminal (e.g. the VTEM state machine).
#pragma once

#include <modbus/modbus.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace softarm::test {

struct Request {
  int function = 0;
  int address = 0;
  int count = 0;
  std::vector<uint16_t> values;  // FC6 / FC16 only
};

class ModbusTestServer {
 public:
  explicit ModbusTestServer(int port = 0);
  ~ModbusTestServer();

  int port() const { return port_; }

  std::vector<Request> requests();
  size_t requestCount();
  // Waits until at least `n` requests arrived (false after `timeout`).
  bool waitForRequests(size_t n, std::chrono::milliseconds timeout = std::chrono::seconds(10));
  void clearRequests();

  void setHolding(int address, uint16_t v);
  void setInput(int address, uint16_t v);
  uint16_t holding(int address);

  // 0: answer; otherwise the exception code every request gets.
  void setException(int code) { exception_ = code; }
  void setDelay(std::chrono::milliseconds d) { delay_ms_ = static_cast<int>(d.count()); }
  // Closes the current client connection at its next request.
  void dropNext() { drop_ = true; }

  std::function<void(const Request&, modbus_mapping_t*)> on_request;

 private:
  void serve();

  modbus_t* ctx_ = nullptr;
  modbus_mapping_t* map_ = nullptr;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> exception_{0};
  std::atomic<int> delay_ms_{0};
  std::atomic<bool> drop_{false};
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<Request> requests_;
  std::thread thread_;
};

}  // namespace softarm::test
