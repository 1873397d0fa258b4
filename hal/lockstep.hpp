// Lockstep over a real bus: two processes (the firmware and the emulated devices with their
// plant) share one simulated time instead of the wall clock, as PX4's lockstep SITL does with
// its simulator. Used by `gimbal-fw --lockstep` and `gimbal emulate --lockstep` on vcan, where
// User-Mode Linux on a loaded machine cannot pace two real-time processes
// (docs/emulation.md, "Lockstep"); never on a bus with real devices.
//
//   emulator                                   firmware
//   sync(t) ----------------------------------> clock := t; frames held so far released,
//                                               stamped t; tick (poll, step, send commands)
//           <---------------------------------- sync(t): this tick's frames are all out
//   commands released; plant advanced to t + dt
//   (replies, RawIMU, ... sent on the way)
//   sync(t + dt) -----------------------------> ...
//
// A sync frame is an extended frame of 8 data bytes, the simulated time in ns (little-endian,
// signed 64 bit). The emulator's ID is kEmulatorSyncId, the firmware's kFirmwareSyncId: the
// DroneCAN service frames of source nodes 126 and 127, the node IDs DroneCAN leaves to
// maintenance tools, so no configured device sends them. Freestanding, allocation-free.
#pragma once

#include "can_bus.hpp"
#include "interfaces.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::hal::lockstep {

inline constexpr std::uint32_t kEmulatorSyncId = 0x1FFFFFFE;
inline constexpr std::uint32_t kFirmwareSyncId = 0x1FFFFFFF;

constexpr CanFrame sync_frame(std::uint32_t id, TimeNs t) {
  CanFrame f;
  f.id = id;
  f.extended = true;
  f.len = 8;
  const auto u = static_cast<std::uint64_t>(t);
  for (std::size_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(u >> (8 * i));
  return f;
}

/// True (and t set) when f is a well-formed sync frame with the given ID.
constexpr bool parse_sync(const CanFrame& f, std::uint32_t id, TimeNs& t) {
  if (!f.extended || f.rtr || f.id != id || f.len != 8) return false;
  std::uint64_t u = 0;
  for (std::size_t i = 0; i < 8; ++i) u |= std::uint64_t(f.data[i]) << (8 * i);
  t = static_cast<TimeNs>(u);
  return true;
}

/// The simulated time: what the last sync said.
class Clock final : public hal::Clock {
 public:
  TimeNs now_ns() const override { return now_; }
  void set(TimeNs t) { now_ = t; }

 private:
  TimeNs now_ = 0;
};

/// What Port::pump() took from the bus.
enum class Pumped : std::uint8_t {
  sync,     ///< the peer's sync frame (time in Port::pump's argument)
  frame,    ///< another frame: held until release()
  nothing,  ///< nothing within the wait
  error,    ///< the bus refused (down, io_error): the caller should not spin
};

struct PortCounters {
  std::uint32_t syncs_received = 0;
  std::uint32_t syncs_sent = 0;
  std::uint32_t held = 0;          ///< frames held until a sync
  std::uint32_t dropped = 0;       ///< frames that did not fit the hold (a flood): lost
  std::uint32_t bad_syncs = 0;     ///< the peer's sync ID with a wrong length or format
};

/// A CanBus in front of the real one for the side that waits for syncs: the frames received
/// between two syncs are held and handed to this side's own receive() calls (the backend's
/// poll, the emulated devices) only when release() is called, restamped with the simulated
/// time; send() goes straight to the bus. Capacity frames can be held.
template <std::size_t Capacity = 512> class Port final : public CanBus {
 public:
  Port(CanBus& bus, std::uint32_t peer_sync_id, std::uint32_t own_sync_id)
      : bus_(bus), peer_id_(peer_sync_id), own_id_(own_sync_id) {}
  Port(const Port&) = delete;
  Port& operator=(const Port&) = delete;

  /// Takes one frame from the bus, waiting at most wait_ns: the peer's sync (t set) or a frame
  /// to hold.
  Pumped pump(TimeNs wait_ns, TimeNs& t) {
    ReceivedFrame rf;
    const BusStatus s = bus_.receive(rf, wait_ns);
    if (s == BusStatus::timeout) return Pumped::nothing;
    if (s != BusStatus::ok) return Pumped::error;
    if (rf.frame.extended && rf.frame.id == peer_id_) {
      if (parse_sync(rf.frame, peer_id_, t)) {
        count_up(counters_.syncs_received);
        return Pumped::sync;
      }
      count_up(counters_.bad_syncs);
      return Pumped::frame;
    }
    if (rf.frame.extended && rf.frame.id == own_id_) return Pumped::frame;  // our own, echoed back
    if (held_ == Capacity) {
      count_up(counters_.dropped);
      return Pumped::frame;
    }
    hold_[(head_ + held_) % Capacity] = rf;
    ++held_;
    count_up(counters_.held);
    return Pumped::frame;
  }

  /// Every frame held so far becomes receivable, stamped t.
  void release(TimeNs t) {
    for (std::size_t i = 0; i < held_; ++i) hold_[(head_ + i) % Capacity].timestamp_ns = t;
    released_ = held_;
  }

  /// Tells the peer this side is done with time t.
  BusStatus send_sync(TimeNs t) {
    const BusStatus s = bus_.send(sync_frame(own_id_, t));
    if (s == BusStatus::ok) count_up(counters_.syncs_sent);
    return s;
  }

  const PortCounters& port_counters() const { return counters_; }
  std::size_t held() const { return held_; }

  // CanBus: receive() hands out released frames only (never waits: time stands still between
  // syncs); the rest goes to the bus.
  BusStatus send(const CanFrame& frame) override { return bus_.send(frame); }
  BusStatus receive(ReceivedFrame& out, TimeNs) override {
    if (released_ == 0) return BusStatus::timeout;
    out = hold_[head_];
    head_ = (head_ + 1) % Capacity;
    --held_;
    --released_;
    return BusStatus::ok;
  }
  BusStatus set_filters(const CanFilter* filters, std::size_t count) override { return bus_.set_filters(filters, count); }
  BusState state() const override { return bus_.state(); }
  BusCounters counters() const override { return bus_.counters(); }
  bool fd_enabled() const override { return bus_.fd_enabled(); }
  BusStatus recover() override { return bus_.recover(); }

 private:
  CanBus& bus_;
  std::uint32_t peer_id_, own_id_;
  std::array<ReceivedFrame, Capacity> hold_{};
  std::size_t head_ = 0, held_ = 0, released_ = 0;
  PortCounters counters_{};
};

}  // namespace gimbal::hal::lockstep
