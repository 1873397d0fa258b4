// The commands of the last ticks: what they add to the camera's rate since an IMU sample's
// instant predicts that rate now (the IMU arrives late; the commands' effect, by the model, is
// known at once: a Smith predictor), with the acceleration the camera makes beyond them
// (RatePredictor).
#pragma once

#include "config.hpp"
#include "geometry.hpp"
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
  /// The newest tick's commanded acceleration (only with size() > 0).
  const Vec3<S>& newest_accel() const { return at_(head_).accel; }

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

/// The latency compensation's prediction of the camera's rate (a Smith predictor on the law's
/// model): the IMU sample's rate plus what the commands given since its instant add
/// (CommandHistory::commanded_since) plus, over the sample's age, the acceleration the camera
/// made beyond the commands' (disturbance()). The pose law's attitude is turned over the same
/// age (Controller::predicted_attitude).
///
/// The disturbance: how much faster the camera's rate changed from the previous sample to this
/// one than the commands of that span asked (unmodelled friction, the model's inertia and mass
/// errors), low-passed at 10 Hz (first order: the vibration stays out). A predictor without it
/// takes the rate-loop integral that holds against friction for an acceleration the camera never
/// makes: with the IMU one 500 Hz tick late, a 1 Hz pose loop on a gimbal with 5 mN m of Coulomb
/// friction held 0.39 deg against the PID-only baseline's 0.10 (0.16 with it; session 20).
template <typename S> class RatePredictor {
 public:
  static constexpr S kDisturbanceRate = S(2 * 3.141592653589793 * 10);  ///< the low-pass, 10 Hz [1/s]
  static constexpr hal::TimeNs kDisturbanceSpanNs = 20'000'000;  ///< samples further apart start it afresh

  void reset() {
    history_.reset();
    sample_ns_ = -1;
    learn_from_ns_ = kNone;
    disturbance_.setZero();
  }
  /// A good IMU sample of instant t arrived (t <= now): the prediction runs from it; one not newer
  /// than the last is ignored.
  void take(hal::TimeNs t, hal::TimeNs now) {
    if (t > sample_ns_ && t <= now) {
      learn_from_ns_ = sample_ns_;  // predict() compares this sample with the previous one
      sample_ns_ = t;
    }
  }
  /// The camera's rate at now, from the last taken sample's rate w (in {t}); learns the
  /// disturbance when a fresh sample was taken this tick and learn is true (the loop active: its
  /// commands act). A sample of this instant is used as it is, and learns nothing: with every
  /// sample at its tick's instant the predictor costs no more than a comparison.
  Vec3<S> predict(const Vec3<S>& w, hal::TimeNs now, bool learn) {
    if (!(sample_ns_ >= 0 && sample_ns_ < now)) {  // none yet, or a sample of this instant: nothing to predict
      learn_from_ns_ = kNone;
      since_.setZero();  // what the commands add from this sample to now
      at_ = now;
      return w;
    }
    const Vec3<S> since = history_.commanded_since(sample_ns_, now);
    if (learn_from_ns_ != kNone) learn_disturbance(w, now, since, learn);
    learn_from_ns_ = kNone;
    since_ = since;
    at_ = now;
    return w + since + hal::seconds<S>(now - sample_ns_) * disturbance_;
  }
  /// The tick at now and the tool angular acceleration its command asks for (CommandHistory::push).
  void push(hal::TimeNs now, const Vec3<S>& accel) { history_.push(now, accel); }
  const Vec3<S>& disturbance() const { return disturbance_; }
  /// The last taken sample's instant (-1 before the first).
  hal::TimeNs sample_ns() const { return sample_ns_; }

 private:
  // since: what the commands add from this sample to now. The commands of the span between the
  // two samples are then what the last tick's prediction took from the previous sample to that
  // tick, plus the last tick's command since, less since: no second pass over the record.
  [[gnu::noinline]] void learn_disturbance(const Vec3<S>& w, hal::TimeNs now, const Vec3<S>& since, bool learn) {
    const hal::TimeNs from = learn_from_ns_, span = sample_ns_ - from;
    if (learn && from >= 0 && span <= kDisturbanceSpanNs && history_.size() > 0 && history_.newest() == at_ &&
        history_.oldest() <= from) {
      const S dt = hal::seconds<S>(span);
      const Vec3<S> asked = since_ + hal::seconds<S>(now - at_) * history_.newest_accel() - since;
      const S g = kDisturbanceRate / (S(1) + kDisturbanceRate * dt);  // first order: k = g dt
      disturbance_ += g * (w - sample_rate_ - asked) - (g * dt) * disturbance_;
      flush_tiny<S, 3>(disturbance_);
    } else {
      disturbance_.setZero();
    }
    sample_rate_ = w;
  }

  static constexpr hal::TimeNs kNone = -2;
  // The small state first (short offsets on a Cortex-M), then the record.
  hal::TimeNs sample_ns_ = -1, learn_from_ns_ = kNone;
  hal::TimeNs at_ = 0;                      ///< the last predict()'s instant
  Vec3<S> since_ = Vec3<S>::Zero();         ///< ... and its commanded_since(sample_ns_, at_)
  Vec3<S> disturbance_ = Vec3<S>::Zero();   ///< [rad/s^2, in {t}]
  Vec3<S> sample_rate_ = Vec3<S>::Zero();   ///< the last taken sample's rate [rad/s]
  CommandHistory<S> history_;  // (not value-initialised: its reset() state needs no zeroed ring)
};

}  // namespace gimbal::control
