// No codec touches the heap: every encoder and decoder of hal/protocols/, and the DroneCAN
// receiver, run on thousands of random and well-formed frames inside a window watched by the
// replaced global operator new and (unless ASan owns malloc) interposed malloc/free, for float
// and double. A positive control proves the hooks see an allocation.
#include "../support/alloc_hook.hpp"

#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"
#include "protocols/gm6020.hpp"
#include "protocols/mit.hpp"
#include "protocols/odrive.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace {

using gimbal::hal::CanFrame;
using namespace gimbal::protocols;

void* volatile g_pointer_sink = nullptr;
volatile unsigned g_sink = 0;

struct Counts {
  unsigned long news, mallocs;
  static Counts now() { return {alloc_hook::news.load(), alloc_hook::mallocs.load()}; }
};

constexpr bool kMallocHooked =
#ifdef GIMBAL_TEST_MALLOC_HOOK
    true;
#else
    false;
#endif

TEST(ProtocolAllocation, HooksSeeAStdVector) {
  const Counts before = Counts::now();
  {
    std::vector<int> v(100, 1);
    g_pointer_sink = v.data();
  }
  const Counts after = Counts::now();
  EXPECT_EQ(after.news, before.news + 1);
  if (kMallocHooked) {
    EXPECT_GE(after.mallocs, before.mallocs + 1);
  }
}

template <typename S> void exercise(std::mt19937& rng, const std::vector<CanFrame>& random_frames) {
  mit::Bus<S, 4> bus;
  bus.add({1, 0x11, mit::Variant::damiao, mit::dm4310_24v<S>()});
  bus.add({2, 0x12, mit::Variant::cubemars, mit::ak60_6<S>()});
  dronecan::Receiver<8, 128> rx(dronecan::kGimbalTypes.data(), dronecan::kGimbalTypes.size());
  std::uint64_t now = 0;
  unsigned sink = 0;
  for (const CanFrame& f : random_frames) {
    mit::Message<S> mm;
    sink += unsigned(bus.decode(f, mm));
    gm6020::Message<S> gm;
    sink += unsigned(gm6020::decode(f, gm));
    odrive::Message<S> om;
    sink += unsigned(odrive::decode(f, om));
    if (rx.accept(f, now += 100) == dronecan::RxResult::complete) sink += unsigned(rx.transfer().len);
  }
  // Encoders, and decoders on well-formed input.
  for (int i = 0; i < 1000; ++i) {
    CanFrame f;
    const S x = S(int(rng() % 2001) - 1000) / S(100);
    sink += unsigned(mit::encode_command<S>(1, {x, x, S(10), S(1), x}, mit::dm4310_24v<S>(), f));
    mit::Message<S> mm;
    sink += unsigned(bus.decode(f, mm));
    gm6020::encode_group({gm6020::Mode::voltage, 1, {std::int16_t(i), 0, 0, 0}}, f);
    odrive::Message<S> om;
    om.cmd = odrive::Cmd::get_encoder_estimates;
    om.pos_estimate = x;
    sink += unsigned(odrive::encode(om, f));
    dronecan::RawImu<S> imu;
    imu.rate_gyro_latest[0] = x;
    imu.covariance_len = 6;
    std::uint8_t payload[128];
    const std::size_t n = dronecan::encode_raw_imu(imu, true, payload, sizeof payload);
    CanFrame frames[16];
    const std::size_t k = dronecan::encode_transfer(16, dronecan::kRawImu, 42, std::uint8_t(i), payload, n, false, frames, 16);
    for (std::size_t j = 0; j < k; ++j)
      if (rx.accept(frames[j], now += 100) == dronecan::RxResult::complete) {
        dronecan::RawImu<S> back;
        sink += unsigned(dronecan::decode_raw_imu(rx.transfer().payload, rx.transfer().len, true, back));
      }
  }
  g_sink = sink;
}

template <typename S> class ProtocolNoHeap : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ProtocolNoHeap, Scalars);

TYPED_TEST(ProtocolNoHeap, EveryCodecRunsWithoutAllocating) {
  std::mt19937 rng(9);
  std::vector<CanFrame> frames(5000);  // made before the window
  for (CanFrame& f : frames) {
    f.extended = (rng() & 1) != 0;
    f.fd = (rng() % 8) == 0;
    f.id = static_cast<std::uint32_t>(rng()) & (f.extended ? 0x1FFFFFFFu : 0x7FFu);
    f.len = f.fd ? gimbal::hal::fd_length_for(rng() % 65) : static_cast<std::uint8_t>(rng() % 9);
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
  }
  const Counts before = Counts::now();
  exercise<TypeParam>(rng, frames);
  const Counts after = Counts::now();
  EXPECT_EQ(after.news, before.news);
  EXPECT_EQ(after.mallocs, before.mallocs);
}

}  // namespace
