// softarm-recorder: records the bus into an LCM log, and in the sim lockstep
// acknowledges the clocks it has recorded so the plant never runs ahead of the record.
//
//   softarm-recorder --lcm-url URL --output FILE.lcmlog [--ack [--ack-every N]] [--channel-prefix P]
//
// --ack-every N: acknowledge the clocks whose seq is a multiple of N (and every
// re-sent clock, and the newest one once the bus has been quiet for 1 ms), for
// a plant that keeps up to N or more ticks in flight (softarm-plant
// --recorder-window W >= N); N = 1 acknowledges every clock.
//
// Prints "softarm-recorder: recording" on stderr once subscribed. SIGINT /
// SIGTERM: handles what is already received, closes the log, exits 0.
// Exit codes: 0 done, 1 a write or an ack failed, 2 bad arguments, 3 LCM failure.
#include <poll.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "common/parse_command_line.hpp"
#include "common/sim_link.hpp"
#include "common/signals.hpp"
#include "recorder.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"softarm-recorder: the bus into an LCM log; in sim mode part of the lockstep"};
  std::string url = "udpm://239.255.76.67:7667?ttl=0", output, prefix = "SOFTARM_";
  bool ack = false;
  app.add_option("--lcm-url", url, "LCM URL");
  app.add_option("--output", output, "the LCM log to write")->required();
  app.add_flag("--ack", ack, "acknowledge every <prefix>SIM_CLOCK on <prefix>RECORDER_ACK (sim lockstep)");
  int64_t ack_every = 1;
  app.add_option("--ack-every", ack_every,
                 "--ack: acknowledge the clocks whose seq is a multiple of N, each re-sent one, and the "
                 "newest once the bus is quiet (for softarm-plant --recorder-window >= N)")
      ->check(CLI::PositiveNumber);
  app.add_option("--channel-prefix", prefix, "channel prefix");
  std::optional<int> ack_link_fd;
  app.add_option("--ack-link-fd", ack_link_fd,
                 "--ack: an inherited SOCK_SEQPACKET socket to softarm-plant (its --recorder-link-fd): "
                 "each ack goes over it too");
  if (const auto code = softarm::apps::parseCommandLine(app, "softarm-recorder", argc, argv)) return *code;
  if (ack_link_fd && !ack) return softarm::apps::failWithLine("softarm-recorder", 2, "--ack-link-fd needs --ack");
  std::unique_ptr<softarm::apps::SimLink> ack_link;
  try {
    ack_link = softarm::apps::openSimLink(ack_link_fd, "--ack-link-fd");
  } catch (const std::invalid_argument& e) {
    return softarm::apps::failWithLine("softarm-recorder", 2, e.what());
  }

  struct sigaction action {};
  action.sa_handler = onSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  const sigset_t wait_mask = softarm::apps::blockStopSignals();

  lcm_t* lcm = lcm_create(url.c_str());
  if (lcm == nullptr) {
    std::fprintf(stderr, "softarm-recorder: cannot open LCM at %s\n", url.c_str());
    return 3;
  }
  int code = 0;
  try {
    softarm::recorder::Recorder recorder(lcm, output, prefix, ack, ack_every, ack_link.get());
    std::fprintf(stderr, "softarm-recorder: recording %s to %s%s\n", url.c_str(), output.c_str(),
                 ack ? " (acknowledging clocks)" : "");
    const int fd = lcm_get_fileno(lcm);
    const auto handleReady = [&](int64_t timeout_ns) {
      pollfd p{fd, POLLIN, 0};
      const timespec ts{static_cast<time_t>(timeout_ns / 1000000000), static_cast<long>(timeout_ns % 1000000000)};
      const int ready = ppoll(&p, 1, &ts, &wait_mask);
      if (ready > 0 && (p.revents & POLLIN)) return lcm_handle(lcm) == 0 ? 1 : -1;
      return 0;
    };
    int64_t since_flush = 0;
    const auto counted = [&] {
      if (++since_flush >= 1000) {
        recorder.flush();
        since_flush = 0;
      }
    };
    // A clock waiting for its ack is acknowledged once the bus has been quiet this long.
    constexpr int64_t kQuietAckNs = 1000000;
    // Acknowledging a window (--ack-every > 1), the recorder need not answer
    // at once: it takes what has arrived, then lets the next batch gather for
    // this long — one wake-up of this thread per batch instead of one per
    // datagram, on a machine whose cores the lockstep keeps busy.
    constexpr long kBatchNs = 500000;
    const bool batch = ack && ack_every > 1;
    while (!g_stop) {
      int r = handleReady(recorder.ackPending() ? kQuietAckNs : 100000000);
      if (r > 0) {
        counted();
        int more;
        while ((more = handleReady(0)) > 0) counted();
        if (more < 0) r = -1;
      }
      if (r < 0) {
        std::fprintf(stderr, "softarm-recorder: LCM receive failed\n");
        code = 3;
        break;
      }
      if (r == 0) {
        // Quiet: the newest clock is acknowledged, the log flushed (without
        // acks, in wall mode, at least every ~100 ms of quiet or 1000 events).
        recorder.acknowledgePending();
        recorder.flush();
        since_flush = 0;
      } else if (batch) {
        const timespec pause{0, kBatchNs};
        ppoll(nullptr, 0, &pause, &wait_mask);  // a stop signal ends it
      }
    }
    // What the kernel already holds is part of the run: take it before closing.
    while (handleReady(0) > 0) {
    }
    recorder.flush();
    std::fprintf(stderr, "softarm-recorder: %lld events recorded, %lld clocks acknowledged\n",
                 static_cast<long long>(recorder.events()), static_cast<long long>(recorder.acks()));
    if (recorder.failed() && code == 0) code = 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "softarm-recorder: %s\n", e.what());
    code = 1;
  }
  lcm_destroy(lcm);
  return code;
}
