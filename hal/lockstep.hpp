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
// maintenance tools, so no configured device sends them.
//
// Stamps: within a period the emulated devices send at their own times (a 333 Hz IMU between
// two 1 kHz ticks, a reply 100 us after the tick). A side whose Port has stamp_sends(clock)
// puts a stamp frame (the same 8-byte layout, ID stamp_id(own sync ID): 0x1FFFFEFE for the
// emulator, a service frame from node 126 to itself) before each frame it sends at a simulated
// time other than the last stamp's; the receiving Port stamps the frames that follow with that
// time, as the in-process loopback stamps a frame with its send time. Frames no stamp precedes
// get the releasing sync's time. Freestanding, allocation-free.
#pragma once

#include "can_bus.hpp"
#include "interfaces.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::hal::lockstep {

inline constexpr std::uint32_t kEmulatorSyncId = 0x1FFFFFFE;
inline constexpr std::uint32_t kFirmwareSyncId = 0x1FFFFFFF;

/// The ID of the stamp frames of the side whose sync ID is sync_id (the request bit's
/// neighbour cleared: destination node 126 instead of 127).
constexpr std::uint32_t stamp_id(std::uint32_t sync_id) { return sync_id & ~std::uint32_t(0x100); }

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
  std::uint32_t bad_syncs = 0;     ///< the peer's sync or stamp ID with a wrong length or format
  std::uint32_t stamps_received = 0;
  std::uint32_t stamps_sent = 0;
};

/// A CanBus in front of the real one for the side that waits for syncs: the frames received
/// between two syncs are held and handed to this side's own receive() calls (the backend's
/// poll, the emulated devices) only when release() is called, restamped with the simulated
/// time (the peer's stamp before them, else the sync's); send() goes straight to the bus,
/// after a stamp frame when stamp_sends() gave a clock. Capacity frames can be held.
template <std::size_t Capacity = 512> class Port final : public CanBus {
 public:
  Port(CanBus& bus, std::uint32_t peer_sync_id, std::uint32_t own_sync_id)
      : bus_(bus), peer_id_(peer_sync_id), own_id_(own_sync_id) {}
  Port(const Port&) = delete;
  Port& operator=(const Port&) = delete;

  /// From now on every send() at a time of clock other than the last stamp's is preceded by a
  /// stamp frame with that time (nullptr: no stamps).
  void stamp_sends(const hal::Clock* clock) {
    stamp_clock_ = clock;
    stamp_sent_ = false;
  }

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
    if (rf.frame.extended && rf.frame.id == stamp_id(peer_id_)) {
      TimeNs at = 0;
      if (parse_sync(rf.frame, stamp_id(peer_id_), at)) {
        stamp_ = at;
        stamped_ = true;
        count_up(counters_.stamps_received);
      } else {
        count_up(counters_.bad_syncs);
      }
      return Pumped::frame;
    }
    if (rf.frame.extended && (rf.frame.id == own_id_ || rf.frame.id == stamp_id(own_id_)))
      return Pumped::frame;  // our own, echoed back
    if (held_ == Capacity) {
      count_up(counters_.dropped);
      return Pumped::frame;
    }
    rf.timestamp_ns = stamped_ ? stamp_ : kUnstamped;
    hold_[(head_ + held_) % Capacity] = rf;
    ++held_;
    count_up(counters_.held);
    return Pumped::frame;
  }

  /// Every frame held so far becomes receivable, stamped with its peer's stamp (never later
  /// than t) or else t.
  void release(TimeNs t) {
    for (std::size_t i = released_; i < held_; ++i) {
      TimeNs& ts = hold_[(head_ + i) % Capacity].timestamp_ns;
      if (ts == kUnstamped || ts > t) ts = t;
    }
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
  BusStatus send(const CanFrame& frame) override {
    if (stamp_clock_ != nullptr) {
      const TimeNs t = stamp_clock_->now_ns();
      if (!stamp_sent_ || t != last_stamp_) {
        const BusStatus st = bus_.send(sync_frame(stamp_id(own_id_), t));
        if (st != BusStatus::ok) return st;
        last_stamp_ = t;
        stamp_sent_ = true;
        count_up(counters_.stamps_sent);
      }
    }
    return bus_.send(frame);
  }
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
  static constexpr TimeNs kUnstamped = INT64_MIN;

  CanBus& bus_;
  std::uint32_t peer_id_, own_id_;
  const hal::Clock* stamp_clock_ = nullptr;
  TimeNs last_stamp_ = 0;
  bool stamp_sent_ = false;
  TimeNs stamp_ = 0;
  bool stamped_ = false;
  std::array<ReceivedFrame, Capacity> hold_{};
  std::size_t head_ = 0, held_ = 0, released_ = 0;
  PortCounters counters_{};
};

}  // namespace gimbal::hal::lockstep
