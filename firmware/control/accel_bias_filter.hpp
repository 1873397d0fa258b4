// The accelerometer's bias and the tilt error, by an error-state Kalman filter on the
// low-passed world-frame specific force (docs/tuning.md, "Accelerometer bias").
#pragma once

#include "geometry.hpp"

namespace gimbal::control {

/// A bias b fixed in the sensor reads, through the estimate R of the tool's orientation, as the
/// world-frame residual z = R (a - b_hat) - g e_z = c + R (b - b_hat) + v:
///   c = (g eps_y, -g eps_x, dg): the estimate's tilt error eps (world frame) seen through gravity,
///       and the error dg of the configured |g| (a nuisance state, never fed back);
///   v   the vehicle's acceleration, taken as white of density r [m^2/s^3].
/// While the camera keeps its pose only c + R b is seen; when it turns against gravity, R changes
/// and the two separate, and the filter, which knows since the calibration that c = -R b, takes
/// the changed residual for bias rather than for a tilt. The state's mean is fed back after every
/// update (error state): the tilt into R, the bias into b_hat (both the estimator's); only dg is
/// kept here.
/// Process noise: the tilt's is q_tilt = (2 pi f_c)^2 r (r: the measurement's noise density), so
/// that while the camera keeps its pose the filter corrects the tilt at the complementary filter's
/// crossover f_c; the bias (and dg) walk at q_bias.
template <typename S> class AccelBiasFilter {
 public:
  struct Correction {
    Vec3<S> tilt = Vec3<S>::Zero();  ///< world-frame rotation to apply to the estimate: R <- Exp(tilt) R
    Vec3<S> bias = Vec3<S>::Zero();  ///< added to the bias estimate, in {t} [m/s^2]
  };

  /// sigma: the bias's prior standard deviation per axis [m/s^2]; walk: its random walk
  /// [m/s^2/sqrt(s)].
  void configure(S sigma, S walk, S gravity) {
    sigma_sq_ = sigma * sigma;
    q_bias_ = walk * walk;
    g_ = gravity;
    reset();
  }
  bool enabled() const { return sigma_sq_ > S(0); }

  void reset() {
    for (auto& row : P_)
      for (S& x : row) x = S(0);
    dg_ = S(0);
    started_ = false;
    restart_interval();
  }

  /// The tilt was just set from the accelerometer (the calibration's end, a re-level after a
  /// gap): the residual is zero, so c = -R (b - b_hat) up to residual_var [m^2/s^4] per axis. The
  /// bias's uncertainty is kept after the first start. dg: the residual's vertical part now.
  [[gnu::cold]] void level(const Mat3<S>& R, S dg, S residual_var) {
    if (!started_) {
      reset();
      for (int i = 3; i < 6; ++i) P_[i][i] = sigma_sq_;
      started_ = true;
    }
    // P_cb = -R P_bb, P_cc = R P_bb R^T + residual_var I.
    S Pcb[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        S x = S(0);
        for (int k = 0; k < 3; ++k) x -= R(i, k) * P_[3 + k][3 + j];
        Pcb[i][j] = x;
      }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        S x = i == j ? residual_var : S(0);
        for (int k = 0; k < 3; ++k) x -= Pcb[i][k] * R(j, k);
        P_[i][j] = x;
        P_[i][3 + j] = Pcb[i][j];
        P_[3 + j][i] = Pcb[i][j];
      }
    dg_ = dg;
    restart_interval();
  }
  bool started() const { return started_; }

  /// Unaided: one gated sample, the low-passed world-frame specific force (bias estimate
  /// removed), over dt [s]. The camera is still while samples are taken (the estimator's gate),
  /// so that the tool's orientation at the update stands for the interval's.
  void add(const Vec3<S>& f_world, S dt) {
    f_sum_ += dt * f_world;
    covered_ += dt;
  }
  /// Time passes (gated or not) [s].
  void advance(S dt) { elapsed_ += dt; }
  /// An unaided update is due (kIntervalS since the last).
  bool due() const { return started_ && elapsed_ >= S(kIntervalS); }

  /// Unaided: predict over the interval, then update with its mean when the gate was open for at
  /// least half of it; r: the vehicle's acceleration density squared [m^2/s^3]; R: the tool's
  /// orientation.
  Correction update_interval(const Mat3<S>& R, S r, S q_tilt) {
    predict(q_tilt);
    Correction out;
    if (covered_ >= S(0.5) * elapsed_ && covered_ > S(0)) {
      const S inv = S(1) / covered_;
      Vec3<S> y = f_sum_ * inv;
      y.z() -= g_;
      out = measure(y, R, r / covered_);
    }
    restart_interval();
    return out;
  }

  /// Aided: predict to now, then update with a world-frame residual y (the IMU's specific force
  /// less the expected, over a window) whose bias rows are H (the tool's orientation) and whose
  /// noise variance is var per axis [m^2/s^4].
  Correction update_residual(const Vec3<S>& y, const Mat3<S>& H, S var, S q_tilt) {
    predict(q_tilt);
    const Correction out = measure(y, H, var);
    restart_interval();
    return out;
  }

  /// The bias's least-known direction in {t} (the largest eigenvector of its covariance, by
  /// power iteration) and its variance [m^2/s^4].
  [[gnu::cold]] S least_known(Vec3<S>& v) const {
    int j = 3;
    for (int i = 4; i < 6; ++i)
      if (P_[i][i] > P_[j][j]) j = i;
    v = Vec3<S>(P_[3][j], P_[4][j], P_[5][j]);
    S lambda = S(0);
    for (int k = 0; k < 25; ++k) {
      const S n = v.norm();
      if (!(n > S(0))) return S(0);
      v /= n;
      const Vec3<S> w = bias_covariance_times(v);
      lambda = v.dot(w);
      v = w;
    }
    v.normalize();
    return lambda;
  }
  /// The bias's prior variance per axis [m^2/s^4].
  S prior_variance() const { return sigma_sq_; }

  static constexpr double kIntervalS = 0.1;  ///< between updates [s]

 private:
  Vec3<S> bias_covariance_times(const Vec3<S>& v) const {
    Vec3<S> w;
    for (int i = 0; i < 3; ++i) w(i) = P_[3 + i][3] * v(0) + P_[3 + i][4] * v(1) + P_[3 + i][5] * v(2);
    return w;
  }
  // The state's time update over the elapsed time: random walks.
  void predict(S q_tilt) {
    const S T = elapsed_;
    P_[0][0] += q_tilt * T;
    P_[1][1] += q_tilt * T;
    for (int i = 2; i < 6; ++i) P_[i][i] += q_bias_ * T;
  }
  // The measurement update, K = P H^T (H P H^T + var I)^-1 with H = [I H_b], P <- P - K H P, and
  // the error state's mean K y as the correction to feed back. Plain loops, not unrolled: this
  // runs a few times a second, and it must fit the MCU's flash (at -O3, so that the one tick
  // that runs it stays within an 8 kHz period: 9,800 instructions against -Os's 12,200).
  [[gnu::noinline]] Correction measure(Vec3<S> y, const Mat3<S>& H, S var) {
    y.z() -= dg_;
    S PHt[6][3];  // P H^T = P_(:, c) + P_(:, b) H^T
#pragma GCC unroll 1
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 3; ++k) {
        S x = P_[i][k];
        for (int j = 0; j < 3; ++j) x += P_[i][3 + j] * H(k, j);
        PHt[i][k] = x;
      }
    Mat3<S> Sy;  // H P H^T + var I = PHt_c + H PHt_b
#pragma GCC unroll 1
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) {
        S x = PHt[r][k] + (r == k ? var : S(0));
        for (int j = 0; j < 3; ++j) x += H(r, j) * PHt[3 + j][k];
        Sy(r, k) = x;
      }
    Sy = S(0.5) * (Sy + Sy.transpose()).eval();
    Mat3<S> Si;  // Sy is well conditioned (var I added): adj / det
    adjugate<S>(Sy, Si);
    // det by the first row's expansion, not adjugate()'s a0 . (a1 x a2): the same sum, but in
    // this order float's results stay those the filter was measured with.
    Si /= Sy(0, 0) * Si(0, 0) + Sy(0, 1) * Si(1, 0) + Sy(0, 2) * Si(2, 0);
    S K[6][3];
    S dx[6];
#pragma GCC unroll 1
    for (int i = 0; i < 6; ++i) {
      dx[i] = S(0);
      for (int k = 0; k < 3; ++k) {
        S x = S(0);
        for (int j = 0; j < 3; ++j) x += PHt[i][j] * Si(j, k);
        K[i][k] = x;
        dx[i] += x * y(k);
      }
    }
    // P - K PHt^T, symmetric by construction in exact arithmetic: the mean of both halves.
#pragma GCC unroll 1
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) {
        S a = S(0), b = S(0);
        for (int k = 0; k < 3; ++k) {
          a += K[i][k] * PHt[j][k];
          b += K[j][k] * PHt[i][k];
        }
        const S x = P_[i][j] - S(0.5) * (a + b);
        P_[i][j] = x;
        P_[j][i] = x;
      }
#pragma GCC unroll 1
    for (int i = 0; i < 6; ++i)
      if (!(P_[i][i] > S(0))) P_[i][i] = S(0);
    // c = (g eps_y, -g eps_x, dg): the tilt to undo is -eps.
    Correction out;
    out.tilt = Vec3<S>(dx[1] / g_, -dx[0] / g_, S(0));
    out.bias = Vec3<S>(dx[3], dx[4], dx[5]);
    dg_ += dx[2];
    return out;
  }
  void restart_interval() {
    f_sum_.setZero();
    covered_ = S(0);
    elapsed_ = S(0);
  }

  S P_[6][6] = {};
  Vec3<S> f_sum_ = Vec3<S>::Zero();
  S covered_ = S(0), elapsed_ = S(0);
  S sigma_sq_ = S(0), q_bias_ = S(0), g_ = S(9.81), dg_ = S(0);
  bool started_ = false;
};

}  // namespace gimbal::control
