// libFuzzer target: GM6020 commands and feedback (hal/protocols/gm6020.hpp).
// Invariants: a decoded frame encodes back to the same bytes (feedback: byte 7 is unused and
// comes back as 0); decoded angles lie in [0, 2 pi).
#include "fuzz_input.hpp"
#include "protocols/gm6020.hpp"

using namespace gimbal::protocols;

template <typename S> static void check(const gimbal::hal::CanFrame& f) {
  gm6020::Message<S> m;
  if (gm6020::decode(f, m) != Reject::none) return;
  gimbal::hal::CanFrame g;
  if (m.kind == gm6020::Message<S>::Kind::feedback) {
    FUZZ_CHECK(m.feedback.angle >= S(0) && m.feedback.angle < S(6.2832));
    gm6020::encode_feedback(m.feedback, g);
    for (std::size_t i = 0; i < 7; ++i) FUZZ_CHECK(g.data[i] == f.data[i]);
  } else {
    FUZZ_CHECK(!gm6020::encode_group(m.command, g));
    for (std::size_t i = 0; i < 8; ++i) FUZZ_CHECK(g.data[i] == f.data[i]);
  }
  FUZZ_CHECK(g.id == f.id && g.len == 8);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  while (!in.empty()) {
    gimbal::hal::CanFrame f = in.frame();
    if (!f.extended) f.id = 0x1FE + (f.id % 0x10);  // mostly the IDs of this protocol
    check<float>(f);
    check<double>(f);
  }
  return 0;
}
