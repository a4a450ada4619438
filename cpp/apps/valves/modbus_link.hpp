// The bridge's Modbus TCP connection to the terminal: libmodbus behind RAII,
// one response timeout for every request, and every failure classified into
// what the bridge counts (docs/VALVES.md "Counters"): a Modbus exception (the
// terminal answered, the connection is fine), a timeout (no answer in time:
// the stale answer is flushed before the next request), or a lost connection
// (closed here; the bridge reconnects with back-off).
//
// The context is created once (modbus_new_tcp allocates); connect(), the
// requests and close() do not allocate (libmodbus builds requests and reads
// answers in stack buffers), so the bridge's cycle can use them.
#pragma once

#include <cstdint>
#include <string>

struct _modbus;

namespace softarm::valves {

enum class LinkResult { kOk, kException, kTimeout, kDisconnected, kError };

class ModbusLink {
 public:
  // host, port and unit id of the terminal; response timeout [s].
  ModbusLink(const std::string& host, int port, int unit_id, double response_timeout);
  ~ModbusLink();
  ModbusLink(const ModbusLink&) = delete;
  ModbusLink& operator=(const ModbusLink&) = delete;

  bool connected() const { return connected_; }
  LinkResult connect();
  void close();

  // function 16: one request of `count` words; function 6: one FC6 per word
  // (at address + i * stride).
  LinkResult write(int function, int address, int count, const uint16_t* words, int stride = 1);
  // function 3 (holding) or 4 (input registers), `count` words into `words`.
  LinkResult read(int function, int address, int count, uint16_t* words);

  // The last error's text (libmodbus' modbus_strerror, static storage), and
  // the exception code of the last kException.
  const char* lastError() const { return last_error_; }
  int lastExceptionCode() const { return last_exception_; }

 private:
  LinkResult fail();

  _modbus* ctx_ = nullptr;
  bool connected_ = false;
  bool flush_pending_ = false;
  const char* last_error_ = "";
  int last_exception_ = 0;
};

const char* toString(LinkResult r);

}  // namespace softarm::valves
