// The smoothed sign of Coulomb friction, tanh(x), for the rate loop's friction feed-forward and
// the plant's joint friction.
//
// glibc's tanh goes through expm1 (about 100 instructions here, three calls per tick: 5 % of the
// tick, docs/performance.md). A friction torque needs tanh to an absolute accuracy, not a
// relative one near 0: tanh|x| = 1 - 2 / (exp(2|x|) + 1) with one exp is within a few ulp of 1
// of the C library's everywhere (tests/core/test_smooth_sign.cpp); beyond |x| = 20 it is +-1 in
// both scalars. NaN passes through.
#pragma once

#include <cmath>

namespace gimbal {

template <typename S> inline S smooth_sign(S x) {
  const S a = x < S(0) ? -x : x;
  if (!(a < S(20))) return x != x ? x : (x < S(0) ? S(-1) : S(1));
  const S t = S(1) - S(2) / (std::exp(S(2) * a) + S(1));
  return x < S(0) ? -t : t;
}

}  // namespace gimbal
