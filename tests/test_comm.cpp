// Comm's own helpers that need no MPI job.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hmcrad/comm.hpp"

namespace {

int nodelay(int fd) {
  int on = -1;
  socklen_t length = sizeof on;
  if (getsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, &length) != 0) return -1;
  return on;
}

}  // namespace

// MPI_Finalize is preceded by this (Comm's destructor): a TCP socket's Nagle must be off afterwards,
// whatever else the process has open (a pipe, a datagram socket, a Unix-domain socket) left as it was.
TEST(Comm, DisablesNagleOnEveryTcpSocketAndLeavesOtherDescriptors) {
  const int tcp = socket(AF_INET, SOCK_STREAM, 0);
  const int tcp6 = socket(AF_INET6, SOCK_STREAM, 0);  // -1 where the kernel has no IPv6
  const int udp = socket(AF_INET, SOCK_DGRAM, 0);
  int unix_pair[2] = {-1, -1}, pipe_ends[2] = {-1, -1};
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, unix_pair), 0);
  ASSERT_EQ(pipe(pipe_ends), 0);
  ASSERT_GE(tcp, 0);
  ASSERT_GE(udp, 0);
  ASSERT_EQ(nodelay(tcp), 0) << "a new TCP socket has Nagle on";

  const int changed = hmcrad::Comm::disable_nagle_on_tcp_sockets();

  EXPECT_EQ(nodelay(tcp), 1);
  if (tcp6 >= 0) {
    EXPECT_EQ(nodelay(tcp6), 1);
  }
  EXPECT_GE(changed, tcp6 >= 0 ? 2 : 1);
  int type = 0;
  socklen_t length = sizeof type;
  EXPECT_EQ(getsockopt(udp, SOL_SOCKET, SO_TYPE, &type, &length), 0);
  EXPECT_EQ(type, SOCK_DGRAM);
  EXPECT_EQ(write(pipe_ends[1], "x", 1), 1);  // still a working pipe
  char c = 0;
  EXPECT_EQ(read(pipe_ends[0], &c, 1), 1);
  for (int fd : {tcp, tcp6, udp, unix_pair[0], unix_pair[1], pipe_ends[0], pipe_ends[1]})
    if (fd >= 0) close(fd);
}
