// No per-tick function of firmware/core touches the heap, for float and double.
//
// Three independent hooks watch a window in which every per-tick function runs thousands
// of times: Eigen's own (EIGEN_RUNTIME_NO_MALLOC with set_is_malloc_allowed(false); its
// check is an eigen_assert, which NDEBUG would compile out, so eigen_assert is routed to a
// counter here), replaced global operator new/delete, and, unless the build uses
// AddressSanitizer (which owns malloc), malloc/calloc/realloc/free interposed and forwarded
// to glibc's __libc_* entry points. Positive controls prove that each hook sees an
// allocation, so the test can fail.

#include "../support/alloc_hook.hpp"

#include "core/dynamics.hpp"
#include "random_model.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace {

using namespace gimbal;
using gimbal::test::Case;
using gimbal::test::Rng;

void* volatile g_pointer_sink = nullptr;  // keeps the positive controls' allocations alive
volatile double g_sink = 0;               // keeps the per-tick results alive

/// Counter readings; a window of code has allocated iff two readings differ.
struct Counts {
  unsigned long eigen, news, deletes, mallocs, frees;
  static Counts now() {
    return {alloc_hook::eigen_failures.load(), alloc_hook::news.load(), alloc_hook::deletes.load(),
            alloc_hook::mallocs.load(), alloc_hook::frees.load()};
  }
};

/// Runs f with Eigen's heap forbidden and returns the counter readings before and after.
template <typename F> std::pair<Counts, Counts> watch(F&& f) {
  const Counts before = Counts::now();
  Eigen::internal::set_is_malloc_allowed(false);
  f();
  Eigen::internal::set_is_malloc_allowed(true);
  return {before, Counts::now()};
}

constexpr bool kMallocHooked =
#ifdef GIMBAL_TEST_MALLOC_HOOK
    true;
#else
    false;
#endif

// Positive controls: every hook sees an allocation, so the tests below can fail.
TEST(AllocationHooks, SeeAStdVector) {
  const auto [before, after] = watch([] {
    std::vector<int> v(100, 1);
    g_pointer_sink = v.data();
  });
  EXPECT_EQ(after.news, before.news + 1);
  EXPECT_EQ(after.deletes, before.deletes + 1);
  if (kMallocHooked) {
    EXPECT_GE(after.mallocs, before.mallocs + 1);
    EXPECT_GE(after.frees, before.frees + 1);
  }
  EXPECT_EQ(after.eigen, before.eigen);  // not an Eigen allocation
}

TEST(AllocationHooks, SeeADynamicEigenVector) {
  alloc_hook::quiet = true;
  const auto [before, after] = watch([] {
    Eigen::VectorXd x = Eigen::VectorXd::Ones(100);
    g_pointer_sink = x.data();
  });
  alloc_hook::quiet = false;
  EXPECT_GE(after.eigen, before.eigen + 1);  // EIGEN_RUNTIME_NO_MALLOC fired
  if (kMallocHooked) {
    EXPECT_GE(after.mallocs, before.mallocs + 1);
  }
}

TEST(AllocationHooks, SeeMalloc) {
  if (!kMallocHooked) GTEST_SKIP() << "malloc belongs to the sanitizer in this build";
  const auto [before, after] = watch([] {
    void* p = std::malloc(64);
    g_pointer_sink = p;
    std::free(p);
  });
  EXPECT_EQ(after.mallocs, before.mallocs + 1);
  EXPECT_EQ(after.frees, before.frees + 1);
}

template <typename C> class NoAllocation : public ::testing::Test {};
#ifdef GIMBAL_TEST_PRODUCT_SIZES
// The aarch64 leg (GIMBAL_TEST_PRODUCT_SIZES) runs the product's size in both scalars: what it
// checks is the other architecture (FMA contraction, NEON packets, alignment), not every N,
// which this host's release build runs (each (scalar, N) pair costs CPU time to compile).
using Cases = ::testing::Types<Case<float, 3>, Case<double, 3>>;
#else
// Both scalars at the product's size, and the extremes N = 1 and N = 7 (the largest fixed-size
// temporaries) once each.
using Cases = ::testing::Types<Case<float, 1>, Case<float, 3>, Case<double, 3>, Case<double, 7>>;
#endif
TYPED_TEST_SUITE(NoAllocation, Cases, gimbal::test::CaseNames);

constexpr int kTicks = 2000;

// Every per-tick function of the core, kTicks times, with inputs that change from tick to
// tick (fed by the previous results so nothing can be hoisted).
TYPED_TEST(NoAllocation, PerTickFunctions) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(500 + N);
  test::ModelOptions opt;
  opt.friction = true;
  // set-up may allocate (gtest, the generator); the window below may not
  const Model<S, N> model = test::random_model<N>(rng, opt).template cast<S>();
  test::StateOptions so;
  so.tip = true;
  test::State<S, N> s = test::random_state<N>(rng, so).template cast<S>();
  Data<S, N> data;  // one per thread of control, built once
  const auto [before, after] = watch([&] {
    S acc = S(0);
    for (int tick = 0; tick < kTicks; ++tick) {
      s.q(tick % N) += S(1e-3);
      forward_kinematics<S, N>(model, data, s.q);
      body_jacobian<S, N>(model, data);
      body_jacobian_derivative<S, N>(data, s.qd);
      const Mat3N<S, N> Jw = angular_jacobian<S, N>(data);
      const Mat3N<S, N> Jwd = angular_jacobian_derivative<S, N>(data);
      const Vec6<S> Vt = tool_twist<S, N>(data, s.base.twist, s.qd);
      const Vec3<S> w0 = s.base.twist.template head<3>(), w0d = s.base.twist_dot.template head<3>();
      const Vec3<S> wb = base_rate_in_tool<S, N>(data, w0);
      const Vec3<S> wbd = base_rate_in_tool_derivative<S, N>(data, s.qd, w0, w0d);
      const VecN<S, N>& tau = rnea<S, N>(model, data, s.base, s.q, s.qd, s.qdd, s.tip);
      const VecN<S, N>& b = bias_torque<S, N>(model, data, s.base, s.q, s.qd);
      const VecN<S, N>& g = gravity_torque<S, N>(model, data, s.base.pose.R, s.q);
      const MatN<S, N>& M = mass_matrix<S, N>(model, data, s.q);
      const VecN<S, N> f = friction_torque<S, N>(model, s.qd);
      const VecN<S, N>& qdd = forward_dynamics<S, N>(model, data, s.base, s.q, s.qd, s.tau, s.tip);
      // the pose laws' Lie-group work: error, its log, Jacobian inverses, quaternion I/O
      const Mat3<S> Re = data.tool.R.transpose() * so3::exp<S>(Vt.template head<3>());
      const Vec3<S> e = so3::log<S>(Re);
      const Vec3<S> de = so3::right_jacobian_inverse<S>(e) * e + so3::left_jacobian_inverse<S>(e) * wb;
      const Vec4<S> quat = so3::to_quaternion_wxyz<S>(so3::from_quaternion_wxyz<S>(Vec4<S>(S(1), e.x(), e.y(), e.z())));
      acc += Jw.sum() + Jwd.sum() + wbd.sum() + tau.sum() + b.sum() + g.sum() + M.trace() + f.sum() + qdd.sum() +
             de.sum() + quat.sum() + data.base_wrench.sum();
      s.qd(tick % N) = S(0.5) * std::tanh(qdd(tick % N));  // feed back, bounded
    }
    g_sink = static_cast<double>(acc);
  });
  EXPECT_EQ(after.eigen, before.eigen) << "Eigen heap allocation while forbidden";
  EXPECT_EQ(after.news, before.news) << "operator new";
  EXPECT_EQ(after.deletes, before.deletes) << "operator delete";
  EXPECT_EQ(after.mallocs, before.mallocs) << "malloc/calloc/realloc";
  EXPECT_EQ(after.frees, before.frees) << "free";
  EXPECT_TRUE(std::isfinite(static_cast<double>(g_sink)));
}

}  // namespace
