// softarm-modbus-bench-server: the fast Modbus TCP server the valve bridge's
// benchmark runs against (issue 12 item 7), so the figures measure the
// bridge, not a Python server: libmodbus' own server API, one client at a
// time, every register 0..65534 holding and input, answers at once. It
// prints the port it listens on (an ephemeral one with --port 0) as one line
// on stdout, then serves until SIGTERM / SIGINT. Loopback only.
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {
volatile sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  int port = 0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--port") == 0 && i + 1 < argc) {
      port = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--port N]\n", argv[0]);
      return 2;
    }
  }
  struct sigaction action {};
  action.sa_handler = onSignal;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);

  modbus_t* ctx = modbus_new_tcp("127.0.0.1", port);
  modbus_mapping_t* map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, 65535, 0, 65535);
  const int listener = ctx && map ? modbus_tcp_listen(ctx, 1) : -1;
  if (listener < 0) {
    std::fprintf(stderr, "softarm-modbus-bench-server: cannot listen on 127.0.0.1:%d: %s\n", port,
                 modbus_strerror(errno));
    return 1;
  }
  sockaddr_in address{};
  socklen_t length = sizeof address;
  getsockname(listener, reinterpret_cast<sockaddr*>(&address), &length);
  std::printf("%d\n", ntohs(address.sin_port));
  std::fflush(stdout);

  uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
  int client = -1;
  while (!g_stop) {
    pollfd p{client >= 0 ? client : listener, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    if (client < 0) {
      int fd = listener;
      client = modbus_tcp_accept(ctx, &fd);
      continue;
    }
    const int rc = modbus_receive(ctx, query);
    if (rc > 0) {
      modbus_reply(ctx, query, rc, map);
    } else if (rc < 0) {
      ::close(client);
      client = -1;
    }
  }
  if (client >= 0) ::close(client);
  ::close(listener);
  modbus_mapping_free(map);
  modbus_free(ctx);
  return 0;
}
