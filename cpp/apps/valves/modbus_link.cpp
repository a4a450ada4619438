#include "modbus_link.hpp"

#include <modbus/modbus.h>

#include <cerrno>
#include <cmath>
#include <stdexcept>

namespace softarm::valves {

ModbusLink::ModbusLink(const std::string& host, int port, int unit_id, double response_timeout) {
  ctx_ = modbus_new_tcp(host.c_str(), port);
  if (ctx_ == nullptr) throw std::runtime_error("modbus_new_tcp(" + host + "): " + modbus_strerror(errno));
  modbus_set_slave(ctx_, unit_id);
  const double whole = std::floor(response_timeout);
  const auto sec = static_cast<uint32_t>(whole);
  const auto usec = static_cast<uint32_t>(std::lround((response_timeout - whole) * 1e6));
  modbus_set_response_timeout(ctx_, usec >= 1000000 ? sec + 1 : sec, usec >= 1000000 ? 0 : usec);
  // The same limit for the gap between an answer's bytes.
  modbus_set_byte_timeout(ctx_, usec >= 1000000 ? sec + 1 : sec, usec >= 1000000 ? 0 : usec);
  // No libmodbus retries or reconnects of its own: the bridge decides.
  modbus_set_error_recovery(ctx_, MODBUS_ERROR_RECOVERY_NONE);
}

ModbusLink::~ModbusLink() {
  close();
  modbus_free(ctx_);
}

LinkResult ModbusLink::connect() {
  close();
  if (modbus_connect(ctx_) != 0) {
    last_error_ = modbus_strerror(errno);
    return LinkResult::kDisconnected;
  }
  connected_ = true;
  flush_pending_ = false;
  return LinkResult::kOk;
}

void ModbusLink::close() {
  if (connected_) modbus_close(ctx_);
  connected_ = false;
}

LinkResult ModbusLink::fail() {
  const int err = errno;
  last_error_ = modbus_strerror(err);
  if (err > MODBUS_ENOBASE && err <= EMBXGTAR) {
    last_exception_ = err - MODBUS_ENOBASE;
    return LinkResult::kException;
  }
  if (err == ETIMEDOUT) {
    flush_pending_ = true;  // its answer may still come: not to be read as the next one's
    return LinkResult::kTimeout;
  }
  if (err == EMBBADDATA || err == EMBBADCRC || err == EMBBADEXC || err == EMBMDATA || err == EMBBADSLAVE) {
    flush_pending_ = true;
    return LinkResult::kError;
  }
  // ECONNRESET (peer closed), EPIPE, ECONNREFUSED, EBADF, ...: the socket is gone.
  close();
  return LinkResult::kDisconnected;
}

LinkResult ModbusLink::write(int function, int address, int count, const uint16_t* words, int stride) {
  if (!connected_) return LinkResult::kDisconnected;
  if (flush_pending_) {
    modbus_flush(ctx_);
    flush_pending_ = false;
  }
  if (function == 16) {
    if (modbus_write_registers(ctx_, address, count, words) != count) return fail();
    return LinkResult::kOk;
  }
  for (int i = 0; i < count; ++i) {
    if (modbus_write_register(ctx_, address + i * stride, words[i]) != 1) return fail();
  }
  return LinkResult::kOk;
}

LinkResult ModbusLink::read(int function, int address, int count, uint16_t* words) {
  if (!connected_) return LinkResult::kDisconnected;
  if (flush_pending_) {
    modbus_flush(ctx_);
    flush_pending_ = false;
  }
  const int got = function == 3 ? modbus_read_registers(ctx_, address, count, words)
                                : modbus_read_input_registers(ctx_, address, count, words);
  if (got != count) return fail();
  return LinkResult::kOk;
}

const char* toString(LinkResult r) {
  switch (r) {
    case LinkResult::kOk: return "ok";
    case LinkResult::kException: return "exception";
    case LinkResult::kTimeout: return "timeout";
    case LinkResult::kDisconnected: return "disconnected";
    case LinkResult::kError: return "error";
  }
  return "?";
}

}  // namespace softarm::valves
