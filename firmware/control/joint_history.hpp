// The joint states and commands of the last ticks: an IMU sample is matched with the joint
// angles and rates of its own instant (the IMU arrives late; the encoders do not), and the
// commands given since then predict the camera's rate now (a Smith predictor).
#pragma once

#include "config.hpp"
#include "hal/types.hpp"

#include <array>

namespace gimbal::control {

/// A ring of the last Capacity ticks' (time, q, qd, commanded tool angular acceleration), fixed
/// size. at() interpolates q and qd linearly between the two entries about an instant, and holds
/// the oldest (newest) entry before (after) the span.
template <typename S, int N, int Capacity = kJointHistoryTicks> class JointHistory {
  static_assert(Capacity >= 2, "JointHistory: at least two entries");

 public:
  void reset() { size_ = 0; }
  void push(hal::TimeNs t, const VecN<S, N>& q, const VecN<S, N>& qd) {
    if (size_ > 0 && t <= at_(head_).t) {  // a repeated or stepped-back clock: replace the newest
      at_(head_) = Entry{t, q, qd, Vec3<S>::Zero()};
      return;
    }
    head_ = (head_ + 1) % Capacity;
    at_(head_) = Entry{t, q, qd, Vec3<S>::Zero()};
    if (size_ < Capacity) ++size_;
  }
  /// The tool angular acceleration the newest tick's command asks for (in {t}) [rad/s^2]: it acts
  /// from that tick to the next.
  void set_newest_accel(const Vec3<S>& a) {
    if (size_ > 0) at_(head_).accel = a;
  }
  int size() const { return size_; }
  /// The oldest instant held (only with size() > 0).
  hal::TimeNs oldest() const { return at_((head_ + Capacity - (size_ - 1)) % Capacity).t; }
  hal::TimeNs newest() const { return at_(head_).t; }

  /// q and qd at instant t (size() > 0); false when t is before the span (the oldest is given).
  /// What the commands from instant t until now add to the tool's rate (d_rate, the sum of each
  /// tick's acceleration over its share of [t, now]) and to its rotation (d_angle, the integral
  /// of that rate change over [t, now]), in {t}. The newest tick acts until now.
  void commanded_since(hal::TimeNs t, hal::TimeNs now, Vec3<S>& d_rate, Vec3<S>& d_angle) const {
    d_rate.setZero();
    d_angle.setZero();
    hal::TimeNs end = now;  // the end of entry k's interval
    for (int k = 0; k < size_ && end > t; ++k) {
      const Entry& e = at_((head_ + Capacity - k) % Capacity);
      const hal::TimeNs from = e.t > t ? e.t : t, to = end < now ? end : now;
      if (to > from) {
        const S len = hal::nanoseconds<S>(to - from) * S(1e-9), rest = hal::nanoseconds<S>(now - to) * S(1e-9);
        d_rate += len * e.accel;
        d_angle += (len * (S(0.5) * len + rest)) * e.accel;
      }
      end = e.t;
    }
  }

  bool at(hal::TimeNs t, VecN<S, N>& q, VecN<S, N>& qd) const {
    const Entry* newer = &at_(head_);
    if (t >= newer->t) {
      q = newer->q;
      qd = newer->qd;
      return true;
    }
    for (int k = 1; k < size_; ++k) {
      const Entry& older = at_((head_ + Capacity - k) % Capacity);
      if (t >= older.t) {
        const S f = hal::nanoseconds<S>(t - older.t) / hal::nanoseconds<S>(newer->t - older.t);
        q = older.q + f * (newer->q - older.q);
        qd = older.qd + f * (newer->qd - older.qd);
        return true;
      }
      newer = &older;
    }
    q = newer->q;
    qd = newer->qd;
    return false;
  }

 private:
  struct Entry {
    hal::TimeNs t = 0;
    VecN<S, N> q = VecN<S, N>::Zero(), qd = VecN<S, N>::Zero();
    Vec3<S> accel = Vec3<S>::Zero();
  };
  Entry& at_(int i) { return entries_[std::size_t(i)]; }
  const Entry& at_(int i) const { return entries_[std::size_t(i)]; }
  std::array<Entry, std::size_t(Capacity)> entries_{};
  int head_ = 0, size_ = 0;
};

}  // namespace gimbal::control
