// Sensor and actuator models of the plant: the tool IMU, the joint encoders, the motors.
#pragma once

#include "core/model.hpp"
#include "core/smooth_sign.hpp"
#include "hal/types.hpp"
#include "random.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

namespace gimbal::sim {

namespace sensor_detail {
constexpr double kDeg = 0.017453292519943295769;
constexpr double kG = 9.80665;
/// Round to the nearest multiple of lsb (lsb <= 0: unchanged).
inline double quantise(double x, double lsb) { return lsb > 0 ? std::nearbyint(x / lsb) * lsb : x; }
inline double saturate(double x, double range) {
  return range > 0 ? (x > range ? range : (x < -range ? -range : x)) : x;
}
}  // namespace sensor_detail

/// Tool-frame IMU. Noise densities are one-sided amplitude spectral densities of white noise:
/// each sample carries independent noise of sigma = density * sqrt(rate_hz) (the sample is
/// taken as the average over a 1 / rate_hz window of a white process of that density, i.e. an
/// anti-aliased output at the output data rate). Defaults: ICM-42688-P class.
template <typename S> struct ImuConfig {
  S rate_hz = S(1000);    ///< output data rate [Hz]
  S latency_s = S(0);     ///< from the sample instant to when read() can return it [s]
  S gyro_noise_density = S(0.0028 * sensor_detail::kDeg);  ///< [rad/s/sqrt(Hz)]
  S gyro_bias_sigma = S(0.5 * sensor_detail::kDeg);        ///< initial bias per axis ~ N(0, sigma^2) [rad/s]
  Vec3<S> gyro_bias = Vec3<S>::Zero();                     ///< fixed bias added to the drawn one [rad/s]
  S gyro_bias_walk = S(0);     ///< rate random walk: bias += walk sqrt(dt) N(0,1) per sample [rad/s/sqrt(s)]
  S gyro_lsb = S(2000.0 / 32768.0 * sensor_detail::kDeg);  ///< 16 bit at +-2000 deg/s; 0 = not quantised
  S gyro_range = S(2000.0 * sensor_detail::kDeg);          ///< saturation [rad/s]; 0 = none
  S accel_noise_density = S(70e-6 * sensor_detail::kG);    ///< [m/s^2/sqrt(Hz)]
  S accel_bias_sigma = S(0.02);                            ///< initial bias per axis [m/s^2]
  Vec3<S> accel_bias = Vec3<S>::Zero();                    ///< fixed bias [m/s^2]
  S accel_lsb = S(16.0 * sensor_detail::kG / 32768.0);     ///< 16 bit at +-16 g; 0 = not quantised
  S accel_range = S(16.0 * sensor_detail::kG);             ///< saturation [m/s^2]; 0 = none
};

/// Noise, bias and quantisation of the IMU, applied to the true rate and specific force.
/// Draws from four independent streams (initial biases, gyro noise, accel noise, bias walk).
template <typename S> class ImuModel {
 public:
  ImuModel(const ImuConfig<S>& config, const Rng& rng)
      : config_(config), gyro_noise_(rng.fork(1)), accel_noise_(rng.fork(2)), walk_(rng.fork(3)) {
    Rng bias = rng.fork(0);
    for (int a = 0; a < 3; ++a) {
      gyro_bias_(a) = double(config.gyro_bias(a)) + double(config.gyro_bias_sigma) * bias.normal();
      accel_bias_(a) = double(config.accel_bias(a)) + double(config.accel_bias_sigma) * bias.normal();
    }
    const double rate = double(config.rate_hz);
    gyro_sigma_ = double(config.gyro_noise_density) * std::sqrt(rate);
    accel_sigma_ = double(config.accel_noise_density) * std::sqrt(rate);
    walk_step_ = double(config.gyro_bias_walk) / std::sqrt(rate);
  }

  /// One sample from the true body rate and specific force of {t} (in {t}); advances the bias walk.
  hal::ImuSample<S> measure(const Vec3<S>& rate_true, const Vec3<S>& specific_force_true, hal::TimeNs t_ns) {
    hal::ImuSample<S> out;
    for (int a = 0; a < 3; ++a) {
      const double g = double(rate_true(a)) + gyro_bias_(a) + gyro_sigma_ * gyro_noise_.normal();
      const double f = double(specific_force_true(a)) + accel_bias_(a) + accel_sigma_ * accel_noise_.normal();
      out.gyro(a) = S(sensor_detail::quantise(sensor_detail::saturate(g, double(config_.gyro_range)),
                                              double(config_.gyro_lsb)));
      out.accel(a) = S(sensor_detail::quantise(sensor_detail::saturate(f, double(config_.accel_range)),
                                               double(config_.accel_lsb)));
    }
    if (walk_step_ > 0)
      for (int a = 0; a < 3; ++a) gyro_bias_(a) += walk_step_ * walk_.normal();
    out.timestamp_ns = t_ns;
    out.valid = true;
    return out;
  }

  /// The current gyro and accelerometer biases (truth, for tests and logs).
  Vec3<S> gyro_bias() const { return gyro_bias_.cast<S>(); }
  Vec3<S> accel_bias() const { return accel_bias_.cast<S>(); }
  /// Per-sample white-noise standard deviations [rad/s], [m/s^2].
  double gyro_sigma() const { return gyro_sigma_; }
  double accel_sigma() const { return accel_sigma_; }
  const ImuConfig<S>& config() const { return config_; }

 private:
  ImuConfig<S> config_;
  Rng gyro_noise_, accel_noise_, walk_;
  Vec3<double> gyro_bias_ = Vec3<double>::Zero(), accel_bias_ = Vec3<double>::Zero();
  double gyro_sigma_ = 0, accel_sigma_ = 0, walk_step_ = 0;
};

/// How the drive's velocity is formed.
enum class EncoderVelocity : std::uint8_t {
  difference,  ///< difference of the quantised positions of two replies over their time interval
  truth,       ///< the true joint rate (a drive with an ideal velocity observer)
};

/// Joint encoders: the position is the true angle rounded to the nearest count.
template <typename S> struct EncoderConfig {
  std::uint32_t counts_per_rev = 1u << 14;  ///< 0 = ideal (no quantisation)
  EncoderVelocity velocity = EncoderVelocity::difference;

  double lsb() const { return counts_per_rev > 0 ? 6.283185307179586476925 / double(counts_per_rev) : 0.0; }
  S quantise(S q) const { return S(sensor_detail::quantise(double(q), lsb())); }
};

/// A joint motor and its driver.
template <typename S> struct MotorConfig {
  /// |command| is clamped to this [N m]; infinity = use the model's effort_limit.
  S torque_limit = std::numeric_limits<S>::infinity();
  /// Torque (current) loop bandwidth: first-order lag tau-dot = 2 pi f (command - tau); 0 = ideal.
  S bandwidth_hz = S(0);
  /// Friction of the motor bearings, on top of the model's joint friction [N m s/rad], [N m].
  S viscous = S(0);
  S coulomb = S(0);
  /// Coulomb friction is smoothed as coulomb tanh(qd / coulomb_velocity): a damping of
  /// coulomb / coulomb_velocity at rest, which the plant's step keeps stable
  /// (PlantSimulation::stable_step_s; the 3-axis gimbal's is 400 /s, far from its 8 kHz step).
  S coulomb_velocity = S(0.02);
  /// Cogging torque amplitude sin(cycles q + phase) [N m], cycles per revolution.
  S cogging = S(0);
  int cogging_cycles = 42;
  S cogging_phase = S(0);

  /// Torque the motor loses to its own friction and cogging at (q, qd) [N m].
  S loss(S q, S qd) const {
    S t = viscous * qd;
    if (coulomb != S(0)) t += coulomb * smooth_sign<S>(qd / coulomb_velocity);
    if (cogging != S(0)) t += cogging * std::sin(S(cogging_cycles) * q + cogging_phase);
    return t;
  }
};

}  // namespace gimbal::sim
