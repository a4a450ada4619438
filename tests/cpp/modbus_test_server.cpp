#include "modbus_test_server.hpp"

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <stdexcept>

namespace softarm::test {

ModbusTestServer::ModbusTestServer(int port) {
  ctx_ = modbus_new_tcp("127.0.0.1", port);
  map_ = modbus_mapping_new_start_address(0, 0, 0, 0, 0, 65535, 0, 65535);
  if (ctx_ == nullptr || map_ == nullptr) throw std::runtime_error("modbus test server: no context");
  listen_fd_ = modbus_tcp_listen(ctx_, 1);
  if (listen_fd_ < 0) throw std::runtime_error("modbus test server: cannot listen");
  sockaddr_in address{};
  socklen_t length = sizeof address;
  getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&address), &length);
  port_ = ntohs(address.sin_port);
  thread_ = std::thread([this] { serve(); });
}

ModbusTestServer::~ModbusTestServer() {
  stop_ = true;
  thread_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  modbus_close(ctx_);
  modbus_mapping_free(map_);
  modbus_free(ctx_);
}

void ModbusTestServer::serve() {
  uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
  int client = -1;
  while (!stop_) {
    pollfd p{client >= 0 ? client : listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 20) <= 0) continue;
    if (client < 0) {
      int fd = listen_fd_;
      client = modbus_tcp_accept(ctx_, &fd);
      continue;
    }
    const int rc = modbus_receive(ctx_, query);
    if (rc <= 0) {  // closed by the client, or garbage
      ::close(client);
      client = -1;
      continue;
    }
    Request r;
    const int header = modbus_get_header_length(ctx_);
    r.function = query[header];
    r.address = (query[header + 1] << 8) | query[header + 2];
    if (r.function == 6) {
      r.count = 1;
      r.values.push_back(static_cast<uint16_t>((query[header + 3] << 8) | query[header + 4]));
    } else {
      r.count = (query[header + 3] << 8) | query[header + 4];
    }
    if (r.function == 16) {
      for (int i = 0; i < r.count; ++i) {
        r.values.push_back(static_cast<uint16_t>((query[header + 6 + 2 * i] << 8) | query[header + 7 + 2 * i]));
      }
    }
    if (drop_.exchange(false)) {
      ::close(client);
      client = -1;
      std::lock_guard<std::mutex> lock(mutex_);
      requests_.push_back(r);
      arrived_.notify_all();
      continue;
    }
    if (delay_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_.load()));
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (exception_ != 0) {
        modbus_reply_exception(ctx_, query, static_cast<unsigned>(exception_.load()));
      } else {
        modbus_reply(ctx_, query, rc, map_);
        if (on_request) on_request(r, map_);
      }
      requests_.push_back(r);
    }
    arrived_.notify_all();
  }
  if (client >= 0) ::close(client);
}

std::vector<Request> ModbusTestServer::requests() {
  std::lock_guard<std::mutex> lock(mutex_);
  return requests_;
}

size_t ModbusTestServer::requestCount() {
  std::lock_guard<std::mutex> lock(mutex_);
  return requests_.size();
}

bool ModbusTestServer::waitForRequests(size_t n, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  return arrived_.wait_for(lock, timeout, [&] { return requests_.size() >= n; });
}

void ModbusTestServer::clearRequests() {
  std::lock_guard<std::mutex> lock(mutex_);
  requests_.clear();
}

void ModbusTestServer::setHolding(int address, uint16_t v) {
  std::lock_guard<std::mutex> lock(mutex_);
  map_->tab_registers[address] = v;
}

void ModbusTestServer::setInput(int address, uint16_t v) {
  std::lock_guard<std::mutex> lock(mutex_);
  map_->tab_input_registers[address] = v;
}

uint16_t ModbusTestServer::holding(int address) {
  std::lock_guard<std::mutex> lock(mutex_);
  return map_->tab_registers[address];
}

}  // namespace softarm::test
