// The commands of the last ticks: what they add to the camera's rate since an IMU sample's
// instant predicts that rate now (the IMU arrives late; the commands' effect, by the model, is
// known at once: a Smith predictor).
#pragma once

#include "config.hpp"
#include "hal/types.hpp"

#include <array>

namespace gimbal::control {

/// A ring of the last Capacity ticks' (time, commanded tool angular acceleration), fixed size.
template <typename S, int Capacity = kCommandHistoryTicks> class CommandHistory {
  static_assert(Capacity >= 2, "CommandHistory: at least two entries");

 public:
  void reset() { size_ = 0; }
  /// The tick at t and the tool angular acceleration its command asks for (in {t}) [rad/s^2]: it
  /// acts from that tick to the next.
  void push(hal::TimeNs t, const Vec3<S>& accel) {
    if (size_ == 0 || t > at_(head_).t) {  // else a repeated or stepped-back clock: replace the newest
      head_ = (head_ + 1) % Capacity;
      if (size_ < Capacity) ++size_;
    }
    at_(head_) = Entry{t, accel};
  }
  int size() const { return size_; }
  /// The oldest and newest instants held (only with size() > 0).
  hal::TimeNs oldest() const { return at_((head_ + Capacity - (size_ - 1)) % Capacity).t; }
  hal::TimeNs newest() const { return at_(head_).t; }

  /// What the commands from instant t until now add to the tool's rate: the sum of each tick's
  /// acceleration over its share of [t, now], in {t}. The newest tick acts until now; before the
  /// oldest entry nothing is known (zero).
  Vec3<S> commanded_since(hal::TimeNs t, hal::TimeNs now) const {
    Vec3<S> d_rate = Vec3<S>::Zero();
    if (!(now > t)) return d_rate;
    // In offsets before now (32 bits: a span of at most 2.1 s, far beyond the record's).
    const std::int32_t span = now - t < 2'000'000'000 ? std::int32_t(now - t) : 2'000'000'000;
    std::int32_t end = 0;  // entry k acts over [start, end) before now
    for (int k = 0; k < size_ && end < span; ++k) {
      const Entry& e = at_((head_ + Capacity - k) % Capacity);
      const hal::TimeNs age = now - e.t;
      const std::int32_t start = age < span ? std::int32_t(age) : span;
      if (start > end) {
        d_rate += (S(start - end) * S(1e-9)) * e.accel;
        end = start;
      }
    }
    return d_rate;
  }

 private:
  struct Entry {  // (no initialisers: only the size_ entries written are read)
    hal::TimeNs t;
    Vec3<S> accel;
  };
  Entry& at_(int i) { return entries_[std::size_t(i)]; }
  const Entry& at_(int i) const { return entries_[std::size_t(i)]; }
  std::array<Entry, std::size_t(Capacity)> entries_;
  int head_ = 0, size_ = 0;
};

}  // namespace gimbal::control
