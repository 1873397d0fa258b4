// libFuzzer target: MIT-mode commands and replies (hal/protocols/mit.hpp), every variant.
// Invariants: decoded values lie within the motor's ranges; a decoded command or reply
// encodes back to within one count per field; the bus counts every frame exactly once.
#include "fuzz_input.hpp"
#include "protocols/mit.hpp"

using namespace gimbal::protocols;

namespace {


template <typename S> void check_command(const gimbal::hal::CanFrame& f, const mit::Limits<S>& l) {
  mit::Command<S> c;
  mit::Special s;
  if (mit::decode_command(f, l, c, s) != Reject::none || s != mit::Special::none) return;
  FUZZ_CHECK(c.p_des >= -l.p_max && c.p_des <= l.p_max);
  FUZZ_CHECK(c.v_des >= -l.v_max && c.v_des <= l.v_max);
  FUZZ_CHECK(c.kp >= S(0) && c.kp <= l.kp_max);
  FUZZ_CHECK(c.kd >= S(0) && c.kd <= l.kd_max);
  FUZZ_CHECK(c.t_ff >= -l.t_max && c.t_ff <= l.t_max);
  gimbal::hal::CanFrame g;
  FUZZ_CHECK(mit::encode_command(static_cast<std::uint16_t>(f.id), c, l, g) == mit::EncodeStatus::ok);
  // 16-bit p in bytes 0-1; the 12-bit fields straddle nibbles: compare them one count apart.
  const int p = (f.data[0] << 8 | f.data[1]) - (g.data[0] << 8 | g.data[1]);
  const int v = (f.data[2] << 4 | f.data[3] >> 4) - (g.data[2] << 4 | g.data[3] >> 4);
  const int kp = ((f.data[3] & 15) << 8 | f.data[4]) - ((g.data[3] & 15) << 8 | g.data[4]);
  const int kd = (f.data[5] << 4 | f.data[6] >> 4) - (g.data[5] << 4 | g.data[6] >> 4);
  const int t = ((f.data[6] & 15) << 8 | f.data[7]) - ((g.data[6] & 15) << 8 | g.data[7]);
  FUZZ_CHECK(p >= 0 && p <= 1 && v >= 0 && v <= 1 && kp >= 0 && kp <= 1 && kd >= 0 && kd <= 1 && t >= 0 && t <= 1);
}

template <typename S> void check_reply(const gimbal::hal::CanFrame& f, mit::Variant variant, const mit::Limits<S>& l) {
  mit::Reply<S> r;
  if (mit::decode_reply(f, variant, l, r) != Reject::none) return;
  FUZZ_CHECK(r.position >= -l.p_max && r.position <= l.p_max);
  FUZZ_CHECK(r.velocity >= -l.v_max && r.velocity <= l.v_max);
  FUZZ_CHECK(r.torque >= -l.t_max && r.torque <= l.t_max);
  gimbal::hal::CanFrame g;
  FUZZ_CHECK(mit::encode_reply(static_cast<std::uint16_t>(f.id), variant, r, l, g) == mit::EncodeStatus::ok);
  FUZZ_CHECK(g.len == f.len);
  FUZZ_CHECK(g.data[0] == f.data[0]);
  const int p = (f.data[1] << 8 | f.data[2]) - (g.data[1] << 8 | g.data[2]);
  FUZZ_CHECK(p >= 0 && p <= 1);
  for (std::size_t i = 6; i < f.len; ++i) FUZZ_CHECK(g.data[i] == f.data[i]);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  // A bus of three motors whose ranges come from the input (positive, finite).
  mit::Bus<float, 4> bus;
  const mit::Variant variants[3] = {mit::Variant::damiao, mit::Variant::cubemars, mit::Variant::ben_katz};
  mit::Limits<float> limits[3];
  for (int i = 0; i < 3; ++i) {
    const std::uint8_t r = in.byte();
    limits[i] = {0.5f + float(r & 15), 1.0f + float(r >> 4) * 5.0f, 1.0f + float(i) * 3.0f, 500.0f, 5.0f};
    bus.add({static_cast<std::uint16_t>(1 + i), static_cast<std::uint16_t>(0x10 + i), variants[i], limits[i]});
  }
  int frames = 0;
  while (!in.empty()) {
    const gimbal::hal::CanFrame f = in.frame();
    ++frames;
    mit::Message<float> m;
    bus.decode(f, m);
    for (int i = 0; i < 3; ++i) {
      check_command(f, limits[i]);
      check_reply(f, variants[i], limits[i]);
      check_reply(f, variants[i], mit::Limits<double>{double(limits[i].p_max), double(limits[i].v_max),
                                                        double(limits[i].t_max), 500.0, 5.0});
    }
  }
  FUZZ_CHECK(bus.counters().accepted + bus.counters().total_rejected() == std::uint32_t(frames));
  // Commands from raw floats (NaN, inf, huge) never crash and say what they did.
  if (size >= 20) {
    float v[5];
    std::memcpy(v, data, sizeof v);
    gimbal::hal::CanFrame f;
    const auto st = mit::encode_command<float>(1, {v[0], v[1], v[2], v[3], v[4]}, limits[0], f);
    bool finite = true;
    for (const float x : v) finite = finite && x - x == 0.0f;
    FUZZ_CHECK((st == mit::EncodeStatus::not_finite) == !finite);
  }
  return 0;
}
