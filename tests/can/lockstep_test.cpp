// hal/lockstep.hpp: the sync frame codec and the Port that holds frames between syncs, on the
// in-process loopback (the vcan run of tests/fullstack/ drives the same code between two
// processes). The exchange test plays both sides of docs/emulation.md's diagram by hand.
#include "hal/lockstep.hpp"
#include "hal/loopback_bus.hpp"

#include <gtest/gtest.h>

#include <utility>

namespace gimbal::hal {
namespace {

struct StillClock final : Clock {
  TimeNs t = 7'000;
  TimeNs now_ns() const override { return t; }
};

using Net = LoopbackNetwork<3, 64>;

CanFrame data_frame(std::uint32_t id, std::uint8_t b) {
  CanFrame f;
  f.id = id;
  f.len = 1;
  f.data[0] = b;
  return f;
}

TEST(LockstepSync, RoundTripsTimesIncludingTheEnd) {
  for (const TimeNs t : {TimeNs(0), TimeNs(2'000'000), TimeNs(4'998'000'000), TimeNs(-1), TimeNs(INT64_MAX)}) {
    const CanFrame f = lockstep::sync_frame(lockstep::kEmulatorSyncId, t);
    EXPECT_TRUE(f.extended);
    EXPECT_EQ(f.len, 8);
    EXPECT_TRUE(is_well_formed(f));
    TimeNs back = 12345;
    ASSERT_TRUE(lockstep::parse_sync(f, lockstep::kEmulatorSyncId, back));
    EXPECT_EQ(back, t);
  }
  // 2 ms = 0x1E8480, little-endian
  const CanFrame f = lockstep::sync_frame(lockstep::kFirmwareSyncId, 2'000'000);
  EXPECT_EQ(f.data[0], 0x80);
  EXPECT_EQ(f.data[1], 0x84);
  EXPECT_EQ(f.data[2], 0x1E);
  EXPECT_EQ(f.data[3], 0x00);
}

TEST(LockstepSync, RefusesOtherFrames) {
  TimeNs t = 0;
  CanFrame f = lockstep::sync_frame(lockstep::kEmulatorSyncId, 5);
  EXPECT_FALSE(lockstep::parse_sync(f, lockstep::kFirmwareSyncId, t));  // the other side's ID
  CanFrame shorter = f;
  shorter.len = 7;
  EXPECT_FALSE(lockstep::parse_sync(shorter, lockstep::kEmulatorSyncId, t));
  CanFrame standard = f;
  standard.extended = false;
  standard.id = lockstep::kEmulatorSyncId & kMaxStandardId;
  EXPECT_FALSE(lockstep::parse_sync(standard, lockstep::kEmulatorSyncId, t));
  CanFrame remote = f;
  remote.rtr = true;
  EXPECT_FALSE(lockstep::parse_sync(remote, lockstep::kEmulatorSyncId, t));
}

TEST(LockstepPort, HoldsFramesUntilReleasedAndStampsThemWithTheSyncTime) {
  StillClock clock;
  Net net(&clock);
  auto* peer = net.attach();
  auto* mine = net.attach();
  lockstep::Port<8> port(*mine, lockstep::kEmulatorSyncId, lockstep::kFirmwareSyncId);
  ASSERT_EQ(peer->send(data_frame(0x11, 1)), BusStatus::ok);
  ASSERT_EQ(peer->send(data_frame(0x12, 2)), BusStatus::ok);
  ASSERT_EQ(peer->send(lockstep::sync_frame(lockstep::kEmulatorSyncId, 4'000'000)), BusStatus::ok);
  ASSERT_EQ(peer->send(data_frame(0x13, 3)), BusStatus::ok);  // after the sync: the next period's

  TimeNs t = -5;
  ReceivedFrame rf;
  EXPECT_EQ(port.pump(0, t), lockstep::Pumped::frame);
  EXPECT_EQ(port.receive(rf, 1'000'000), BusStatus::timeout);  // held, not yet released
  EXPECT_EQ(port.pump(0, t), lockstep::Pumped::frame);
  ASSERT_EQ(port.pump(0, t), lockstep::Pumped::sync);
  EXPECT_EQ(t, 4'000'000);
  port.release(t);
  EXPECT_EQ(port.pump(0, t), lockstep::Pumped::frame);  // 0x13 arrives after the release
  EXPECT_EQ(port.pump(0, t), lockstep::Pumped::nothing);

  ASSERT_EQ(port.receive(rf, 0), BusStatus::ok);
  EXPECT_EQ(rf.frame.id, 0x11u);
  EXPECT_EQ(rf.timestamp_ns, 4'000'000);  // not the loopback clock's 7000
  ASSERT_EQ(port.receive(rf, 0), BusStatus::ok);
  EXPECT_EQ(rf.frame.id, 0x12u);
  EXPECT_EQ(port.receive(rf, 0), BusStatus::timeout);  // 0x13 waits for the next sync
  port.release(6'000'000);
  ASSERT_EQ(port.receive(rf, 0), BusStatus::ok);
  EXPECT_EQ(rf.frame.id, 0x13u);
  EXPECT_EQ(rf.timestamp_ns, 6'000'000);
  EXPECT_EQ(port.port_counters().held, 3u);
  EXPECT_EQ(port.port_counters().syncs_received, 1u);
  EXPECT_EQ(port.port_counters().dropped, 0u);
}

TEST(LockstepPort, CountsBadSyncsAndOverflowAndIgnoresItsOwnSyncs) {
  StillClock clock;
  Net net(&clock);
  auto* peer = net.attach();
  auto* mine = net.attach();
  lockstep::Port<2> port(*mine, lockstep::kEmulatorSyncId, lockstep::kFirmwareSyncId);
  CanFrame bad = lockstep::sync_frame(lockstep::kEmulatorSyncId, 1);
  bad.len = 4;
  peer->send(bad);
  peer->send(lockstep::sync_frame(lockstep::kFirmwareSyncId, 1));  // another node with our ID (or an echo)
  for (std::uint8_t i = 0; i < 5; ++i) peer->send(data_frame(0x100 + i, i));
  TimeNs t = 0;
  for (int i = 0; i < 7; ++i) EXPECT_EQ(port.pump(0, t), lockstep::Pumped::frame) << i;
  EXPECT_EQ(port.port_counters().bad_syncs, 1u);
  EXPECT_EQ(port.port_counters().held, 2u);
  EXPECT_EQ(port.port_counters().dropped, 3u);
  port.release(9);
  ReceivedFrame rf;
  ASSERT_EQ(port.receive(rf, 0), BusStatus::ok);
  EXPECT_EQ(rf.frame.id, 0x100u);  // the oldest kept
  ASSERT_EQ(port.receive(rf, 0), BusStatus::ok);
  EXPECT_EQ(rf.frame.id, 0x101u);
  EXPECT_EQ(port.receive(rf, 0), BusStatus::timeout);
}

// Both sides through their ports: the firmware's commands of tick t reach the emulator when
// the firmware's sync(t) does, the emulator's replies reach the firmware's tick at t + dt.
TEST(LockstepPort, ExchangeDeliversEachTicksFramesInItsPeriod) {
  StillClock clock;
  Net net(&clock);
  lockstep::Port<16> emu(*net.attach(), lockstep::kFirmwareSyncId, lockstep::kEmulatorSyncId);
  lockstep::Port<16> fw(*net.attach(), lockstep::kEmulatorSyncId, lockstep::kFirmwareSyncId);
  auto drain = [](lockstep::Port<16>& p, TimeNs& t) {
    for (;;) {
      const lockstep::Pumped r = p.pump(0, t);
      if (r != lockstep::Pumped::frame) return r;
    }
  };
  const TimeNs dt = 2'000'000;
  TimeNs asked = 0;
  ASSERT_EQ(emu.send_sync(asked), BusStatus::ok);
  for (std::uint8_t k = 0; k < 5; ++k) {
    TimeNs t = -1;
    ASSERT_EQ(drain(fw, t), lockstep::Pumped::sync);
    EXPECT_EQ(t, asked);
    fw.release(t);
    ReceivedFrame rf;
    if (k > 0) {  // the reply to the previous tick's command, stamped with this tick's time
      ASSERT_EQ(fw.receive(rf, 0), BusStatus::ok);
      EXPECT_EQ(rf.frame.id, 0x11u);
      EXPECT_EQ(rf.frame.data[0], k - 1);
      EXPECT_EQ(rf.timestamp_ns, t);
    }
    EXPECT_EQ(fw.receive(rf, 0), BusStatus::timeout);
    fw.send(data_frame(0x01, k));  // this tick's command
    fw.send_sync(t);

    TimeNs done = -1;
    ASSERT_EQ(drain(emu, done), lockstep::Pumped::sync);
    EXPECT_EQ(done, asked);
    emu.release(asked);
    ASSERT_EQ(emu.receive(rf, 0), BusStatus::ok);
    EXPECT_EQ(rf.frame.id, 0x01u);
    EXPECT_EQ(rf.frame.data[0], k);
    emu.send(data_frame(0x11, k));  // the motor's reply
    asked += dt;
    emu.send_sync(asked);
  }
  EXPECT_EQ(fw.port_counters().syncs_received, 5u);
  EXPECT_EQ(emu.port_counters().syncs_received, 5u);
}

// The emulator's devices send between two syncs at their own times (a reply 100 us after the
// tick, a 333 Hz IMU sample at 3.003 ms): with stamp_sends the firmware sees those times, as
// on the in-process loopback, not the releasing sync's.
TEST(LockstepPort, StampedSendsCarryTheirSendTimesAcross) {
  StillClock wire;  // the loopback's own stamps: never what the firmware should see
  wire.t = 123;
  Net net(&wire);
  StillClock plant;
  lockstep::Port<16> emu(*net.attach(), lockstep::kFirmwareSyncId, lockstep::kEmulatorSyncId);
  lockstep::Port<16> fw(*net.attach(), lockstep::kEmulatorSyncId, lockstep::kFirmwareSyncId);
  emu.stamp_sends(&plant);
  plant.t = 1'100'000;
  ASSERT_EQ(emu.send(data_frame(0x11, 1)), BusStatus::ok);
  ASSERT_EQ(emu.send(data_frame(0x12, 2)), BusStatus::ok);  // same time: no second stamp
  plant.t = 3'003'003;
  ASSERT_EQ(emu.send(data_frame(0x13, 3)), BusStatus::ok);
  ASSERT_EQ(emu.send_sync(4'000'000), BusStatus::ok);
  EXPECT_EQ(emu.port_counters().stamps_sent, 2u);

  TimeNs t = 0;
  for (;;) {
    const lockstep::Pumped p = fw.pump(0, t);
    if (p != lockstep::Pumped::frame) {
      ASSERT_EQ(p, lockstep::Pumped::sync);
      break;
    }
  }
  EXPECT_EQ(t, 4'000'000);
  EXPECT_EQ(fw.port_counters().stamps_received, 2u);
  EXPECT_EQ(fw.port_counters().held, 3u);  // the stamps are not handed on
  fw.release(t);
  ReceivedFrame rf;
  const std::pair<std::uint32_t, TimeNs> want[] = {{0x11, 1'100'000}, {0x12, 1'100'000}, {0x13, 3'003'003}};
  for (const auto& [id, ts] : want) {
    ASSERT_EQ(fw.receive(rf, 0), BusStatus::ok);
    EXPECT_EQ(rf.frame.id, id);
    EXPECT_EQ(rf.timestamp_ns, ts);
  }
  EXPECT_EQ(fw.receive(rf, 0), BusStatus::timeout);
}

// A stamp never lets a frame claim a time after the sync that releases it, and a malformed
// stamp is counted, not taken.
TEST(LockstepPort, StampsAreClampedToTheReleaseAndMalformedOnesCounted) {
  StillClock wire;
  Net net(&wire);
  auto* peer = net.attach();
  lockstep::Port<8> fw(*net.attach(), lockstep::kEmulatorSyncId, lockstep::kFirmwareSyncId);
  const std::uint32_t stamp = lockstep::stamp_id(lockstep::kEmulatorSyncId);
  EXPECT_EQ(stamp, 0x1FFFFEFEu);
  EXPECT_NE(stamp, lockstep::stamp_id(lockstep::kFirmwareSyncId));
  CanFrame bad = lockstep::sync_frame(stamp, 1'000);
  bad.len = 3;
  peer->send(bad);
  peer->send(data_frame(0x21, 1));                          // no stamp yet: the sync's time
  peer->send(lockstep::sync_frame(stamp, 9'000'000));       // later than the release
  peer->send(data_frame(0x22, 2));
  TimeNs t = 0;
  for (int i = 0; i < 4; ++i) EXPECT_EQ(fw.pump(0, t), lockstep::Pumped::frame) << i;
  EXPECT_EQ(fw.port_counters().bad_syncs, 1u);
  EXPECT_EQ(fw.port_counters().stamps_received, 1u);
  fw.release(5'000'000);
  ReceivedFrame rf;
  ASSERT_EQ(fw.receive(rf, 0), BusStatus::ok);
  EXPECT_EQ(rf.frame.id, 0x21u);
  EXPECT_EQ(rf.timestamp_ns, 5'000'000);
  ASSERT_EQ(fw.receive(rf, 0), BusStatus::ok);
  EXPECT_EQ(rf.frame.id, 0x22u);
  EXPECT_EQ(rf.timestamp_ns, 5'000'000);
}

}  // namespace
}  // namespace gimbal::hal
