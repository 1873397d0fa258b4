// sin and cos of one angle together, for the joint transforms of every tick.
//
// glibc's double sincos costs about 110 instructions here (it handles every argument
// exactly); joint angles are small, so a two-step Cody-Waite reduction by pi/2 and the
// classic minimax kernels on [-pi/4, pi/4] (Cody and Waite; the coefficients of Sun's
// fdlibm k_sin.c / k_cos.c) give the same values to about 1 ulp in a third of the time.
// Arguments beyond 2^19 pi/2 in magnitude, and non-finite ones, go to the standard library.
//
// Float has its own (and gimbal::sin, gimbal::cos for single calls): newlib's sinf and cosf pull
// about 4 KB of argument reduction (Payne-Hanek's tables) into a Cortex-M image for angles no
// joint reaches, and cost two calls. A three-part Cody-Waite reduction (pi/2 in pieces of 12, 12
// and 24 bits, exact products for |x| < 2^12 pi/2) and the same kernels evaluated in float are
// within 2 ulp of the C library's below 6433 rad; beyond, to about the argument's own ulp; and
// from 2^20 rad, where a float angle's resolution is 0.06 rad or worse, only bounded (from 2^22,
// sin 0 and cos 1). NaN and infinities give NaN.
#pragma once

#include <cmath>
#include <type_traits>

namespace gimbal {

/// Any other scalar: the standard library's (float and double have their own below).
template <typename S> inline void sincos(S x, S& s, S& c) {
  s = std::sin(x);
  c = std::cos(x);
}

namespace detail {
// The fdlibm kernels: sin and cos of r + rt for |r| <= pi/4, rt the tail of a reduced argument.
inline void sincos_kernel(double r, double rt, double& sr, double& cr) {
  const double z = r * r;
  // sin(r + rt) ~ r + r^3 S(z) + rt (1 - z/2)
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double sp = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  const double v = z * r;
  sr = r - ((z * (0.5 * rt - v * sp) - rt) - v * S1);
  // cos(r + rt) ~ 1 - z/2 + z^2 C(z) - r rt, summed so the leading 1 - z/2 loses nothing.
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double cp = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
  const double hz = 0.5 * z;
  const double one_minus_hz = 1.0 - hz;
  cr = one_minus_hz + (((1.0 - one_minus_hz) - hz) + (z * cp - r * rt));
}
// sin and cos of x = k pi/2 + r from those of r.
template <typename S> inline void by_quadrant(long k, S sr, S cr, S& s, S& c) {
  switch (k & 3) {
    case 0: s = sr; c = cr; break;
    case 1: s = cr; c = -sr; break;
    case 2: s = -sr; c = -cr; break;
    default: s = -cr; c = sr; break;
  }
}
// The same kernels in float, their coefficients rounded to float and cut after r^9 and r^8 (the
// next terms are below 3e-9 on |r| <= pi/4, under an ulp); bounded up to |r| = pi/2, where the
// reduction of a huge argument may leave r.
inline void sincos_kernel(float r, float& sr, float& cr) {
  const float z = r * r;
  sr = r + r * z * (-1.66666672e-01f + z * (8.33333377e-03f + z * (-1.98412701e-04f + z * 2.75573143e-06f)));
  cr = 1.0f - 0.5f * z + z * z * (4.16666679e-02f + z * (-1.38888892e-03f + z * (2.48015876e-05f + z * -2.75573143e-07f)));
}
}  // namespace detail

template <> inline void sincos<float>(float x, float& s, float& c) {
  const float a = x < 0.0f ? -x : x;
  if (a < 0.785f) {
    detail::sincos_kernel(x, s, c);
    return;
  }
  if (!(a < 3.0e38f)) {  // infinities and NaN
    s = c = x - x;
    return;
  }
  // x = k pi/2 + r, k by the 1.5 * 2^23 shift (round to nearest, exact for |k| < 2^22).
  constexpr float two_over_pi = 6.36619747e-01f;
  constexpr float pio2_1 = 1.57080078125f;          // 12 bits
  constexpr float pio2_2 = -4.45358455181121826e-06f;  // the next 12
  constexpr float pio2_3 = -8.70551630782756538e-10f;  // the rest, rounded
  constexpr float shift = 12582912.0f;
  float r, kf;
  if (a < 4194304.0f) {
    kf = (x * two_over_pi + shift) - shift;
    r = ((x - kf * pio2_1) - kf * pio2_2) - kf * pio2_3;
  } else {
    // |x| >= 2^22: an integer already, and its quadrant beyond any meaning; bounded: r in the
    // kernels' range.
    kf = 0.0f;
    r = 0.0f;
  }
  if (r > 1.5707964f) r = 1.5707964f;
  if (r < -1.5707964f) r = -1.5707964f;
  float sr, cr;
  detail::sincos_kernel(r, sr, cr);
  detail::by_quadrant(static_cast<long>(kf), sr, cr, s, c);
}

template <> inline void sincos<double>(double x, double& s, double& c) {
  // |x| < 0.785 (below pi/4, so k = 0 below): no reduction, r = x and rt = 0 exactly, the same
  // values as the reduced path gives there, without its arithmetic and quadrant switch.
  if (std::abs(x) < 0.785) {
    detail::sincos_kernel(x, 0.0, s, c);
    return;
  }
  if (!(std::abs(x) < 823549.6)) {  // 2^19 pi/2, and NaN
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  // x = k pi/2 + (r + rt), pi/2 split into pieces whose products with k (|k| < 2^20) are exact.
  constexpr double two_over_pi = 6.36619772367581382433e-01;
  constexpr double pio2_1 = 1.57079632673412561417e+00;   // first 33 bits of pi/2
  constexpr double pio2_2 = 6.07710050630396597660e-11;   // next 33 bits
  constexpr double pio2_2t = 2.02226624879595063154e-21;  // pi/2 - pio2_1 - pio2_2
  // Round to nearest by the 1.5 * 2^52 shift (no call, no SSE4.1 needed; exact for |x| < 2^51).
  constexpr double shift = 6755399441055744.0;
  const double kd = (x * two_over_pi + shift) - shift;
  const long k = static_cast<long>(kd);
  const double t = x - kd * pio2_1;  // exact
  const double w = kd * pio2_2;
  const double r = t - w;
  const double rt = (t - r) - w - kd * pio2_2t;  // tail of the reduced argument
  double sr, cr;
  detail::sincos_kernel(r, rt, sr, cr);
  detail::by_quadrant(k, sr, cr, s, c);
}

/// sin and cos alone: the C library's in double, sincos<float>'s in float.
template <typename S> inline S sin(S x) {
  S s = S(0), c = S(0);
  if constexpr (std::is_same_v<S, float>) sincos<S>(x, s, c); else s = std::sin(x);
  return s;
}
template <typename S> inline S cos(S x) {
  S s = S(0), c = S(0);
  if constexpr (std::is_same_v<S, float>) sincos<S>(x, s, c); else c = std::cos(x);
  return c;
}

}  // namespace gimbal
