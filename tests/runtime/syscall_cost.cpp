// What one system call and one frame on vcan cost where the runtime's latency is measured
// (docs/performance.md, "Latency and jitter on vcan"): inside User-Mode Linux every system call
// traps through ptrace into the UML kernel process, so the floor under IMU-in -> torque-out is
// (system calls on the path) x (this cost), whatever the firmware does.
//
//   syscall_cost [IFACE]     (default vcan0; run inside UML by the vcan_perf label)
//
// Prints the mean cost of clock_gettime(CLOCK_MONOTONIC), getppid() and a classic frame written
// to IFACE, and p50 / p99 / max of one frame written on one socket and received on another
// (write, epoll_wait, recv) in this process.
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/epoll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

namespace {

long long now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<long long>(t.tv_sec) * 1000000000LL + t.tv_nsec;
}

int open_can(const char* name) {
  const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return -1;
  ifreq r{};
  std::snprintf(r.ifr_name, sizeof r.ifr_name, "%s", name);
  if (ioctl(s, SIOCGIFINDEX, &r) < 0) return -1;
  sockaddr_can a{};
  a.can_family = AF_CAN;
  a.can_ifindex = r.ifr_ifindex;
  if (bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0) return -1;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const char* iface = argc > 1 ? argv[1] : "vcan0";
  constexpr int kCalls = 20000, kFrames = 2000;
  long long t0 = now_ns();
  for (int i = 0; i < kCalls; ++i) (void)now_ns();
  std::printf("clock_gettime: %.2f us each\n", static_cast<double>(now_ns() - t0) * 1e-3 / kCalls);
  t0 = now_ns();
  for (int i = 0; i < kCalls; ++i) (void)getppid();
  std::printf("getppid: %.2f us each\n", static_cast<double>(now_ns() - t0) * 1e-3 / kCalls);

  const int tx = open_can(iface), rx = open_can(iface);
  const int ep = epoll_create1(0);
  epoll_event ev{};
  ev.events = EPOLLIN;
  if (tx < 0 || rx < 0 || ep < 0 || epoll_ctl(ep, EPOLL_CTL_ADD, rx, &ev) != 0) {
    std::fprintf(stderr, "syscall_cost: cannot open %s\n", iface);
    return 1;
  }
  can_frame f{};
  f.can_id = 0x123;
  f.can_dlc = 8;
  std::vector<long long> trip(kFrames);
  int lost = 0;
  for (int i = 0; i < kFrames; ++i) {
    const long long s = now_ns();
    if (write(tx, &f, sizeof f) != static_cast<ssize_t>(sizeof f)) ++lost;
    if (epoll_wait(ep, &ev, 1, 100) != 1) ++lost;
    can_frame g{};
    if (recv(rx, &g, sizeof g, MSG_DONTWAIT) != static_cast<ssize_t>(sizeof g)) ++lost;
    trip[std::size_t(i)] = now_ns() - s;
  }
  std::sort(trip.begin(), trip.end());
  std::printf("write + epoll_wait + recv on %s: p50 %.1f us, p99 %.1f us, max %.1f us (%d lost)\n", iface,
              static_cast<double>(trip[kFrames / 2]) * 1e-3, static_cast<double>(trip[kFrames * 99 / 100]) * 1e-3,
              static_cast<double>(trip.back()) * 1e-3, lost);
  t0 = now_ns();
  for (int i = 0; i < kFrames; ++i) (void)!write(tx, &f, sizeof f);
  std::printf("write to %s: %.2f us each\n", iface, static_cast<double>(now_ns() - t0) * 1e-3 / kFrames);
  return lost == 0 ? 0 : 1;
}
