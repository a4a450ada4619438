// The sim lockstep's link (cpp/apps/common/sim_link.hpp) on a real socket
// pair: frames keep their channel, payload and order; a frame too large or
// without a channel is dropped and said so; the peer's close shows as the
// end; a descriptor that is not a SOCK_SEQPACKET Unix socket is refused,
// naming the option.
#include "common/sim_link.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace {

using softarm::apps::SimLink;

struct Pair {
  int fd[2] = {-1, -1};
  Pair() { EXPECT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fd), 0); }
};

TEST(SimLink, FramesKeepTheirChannelPayloadAndOrder) {
  Pair p;
  SimLink a(p.fd[0]), b(p.fd[1]);
  std::vector<std::vector<uint8_t>> sent;
  for (int i = 0; i < 50; ++i) {
    std::vector<uint8_t> payload(static_cast<size_t>(i * 37), static_cast<uint8_t>(i));
    if (!payload.empty()) payload[0] = 0;  // a NUL in the payload is data, not a channel end
    ASSERT_TRUE(a.send(i % 2 ? "SOFTARM_MOCAP" : "SOFTARM_SIM_CLOCK", payload.data(), payload.size()));
    sent.push_back(payload);
  }
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(b.receive(), SimLink::Receive::kMessage) << i;
    EXPECT_STREQ(b.channel(), i % 2 ? "SOFTARM_MOCAP" : "SOFTARM_SIM_CLOCK");
    ASSERT_EQ(b.size(), sent[static_cast<size_t>(i)].size());
    EXPECT_EQ(std::vector<uint8_t>(b.data(), b.data() + b.size()), sent[static_cast<size_t>(i)]);
  }
  EXPECT_EQ(b.receive(), SimLink::Receive::kNone);
}

TEST(SimLink, ALargestClockFitsWhole) {
  Pair p;
  SimLink a(p.fd[0]), b(p.fd[1]);
  const std::string channel = "SOFTARM_SIM_CLOCK";
  const std::vector<uint8_t> payload(SimLink::kMaxFrame - channel.size() - 1, 7);
  ASSERT_TRUE(a.send(channel, payload.data(), payload.size())) << a.errorText();
  ASSERT_EQ(b.receive(), SimLink::Receive::kMessage);
  EXPECT_EQ(b.size(), payload.size());
}

TEST(SimLink, AFrameTooLargeOrWithoutAChannelIsDroppedAndTheNextStillArrives) {
  Pair p;
  SimLink b(p.fd[1]);
  const std::vector<uint8_t> big(SimLink::kMaxFrame + 100, 'x');  // no NUL anywhere either
  const int bigger = static_cast<int>(4 * SimLink::kMaxFrame);
  if (setsockopt(p.fd[0], SOL_SOCKET, SO_SNDBUFFORCE, &bigger, sizeof bigger) != 0) {
    setsockopt(p.fd[0], SOL_SOCKET, SO_SNDBUF, &bigger, sizeof bigger);  // not root: up to 2 × wmem_max
  }
  ASSERT_EQ(send(p.fd[0], big.data(), big.size(), 0), static_cast<ssize_t>(big.size()));
  ASSERT_EQ(send(p.fd[0], "no channel end", 14, 0), 14);
  SimLink a(p.fd[0]);
  ASSERT_TRUE(a.send("SOFTARM_CONTACT", "ok", 2));
  EXPECT_EQ(b.receive(), SimLink::Receive::kTruncated);
  EXPECT_EQ(b.receive(), SimLink::Receive::kTruncated);
  ASSERT_EQ(b.receive(), SimLink::Receive::kMessage);
  EXPECT_STREQ(b.channel(), "SOFTARM_CONTACT");
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(b.data()), b.size()), "ok");
}

TEST(SimLink, ThePeersCloseIsTheEndAndASendToItFails) {
  Pair p;
  SimLink b(p.fd[1]);
  {
    SimLink a(p.fd[0]);
    ASSERT_TRUE(a.send("SOFTARM_VALVE_CMD", "x", 1));
  }  // closes its end
  ASSERT_EQ(b.receive(), SimLink::Receive::kMessage);  // what was sent before the close still arrives
  EXPECT_EQ(b.receive(), SimLink::Receive::kClosed);
  EXPECT_EQ(b.receive(), SimLink::Receive::kClosed);
  EXPECT_FALSE(b.send("SOFTARM_SIM_CLOCK", "y", 1));  // no SIGPIPE: MSG_NOSIGNAL
  EXPECT_FALSE(b.errorText().empty());
}

TEST(SimLink, ADescriptorThatIsNotASeqpacketUnixSocketIsRefusedByName) {
  int pipe_fd[2];
  ASSERT_EQ(pipe(pipe_fd), 0);
  try {
    SimLink link(pipe_fd[0], "--recorder-link-fd");
    FAIL() << "a pipe was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--recorder-link-fd " + std::to_string(pipe_fd[0])), std::string::npos)
        << e.what();
  }
  int stream[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, stream), 0);
  EXPECT_THROW(SimLink{stream[0]}, std::invalid_argument);
  EXPECT_THROW(SimLink{987654}, std::invalid_argument);  // not open
  for (int fd : {pipe_fd[0], pipe_fd[1], stream[0], stream[1]}) close(fd);
}

}  // namespace
