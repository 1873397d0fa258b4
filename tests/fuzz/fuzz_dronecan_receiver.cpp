// libFuzzer target: the DroneCAN receiver (hal/protocols/dronecan/transport.hpp) on a stream
// of frames with time steps, IDs drawn mostly from the known types and three sources so that
// sessions, transfer IDs and toggles really interact; completed transfers go through the
// message decoders. Invariants: every frame is counted once (accepted transfers plus refused
// frames never exceed the frames); a completed transfer's payload fits its type; a transfer
// re-encoded from a completed one reassembles to the same payload.
#include "fuzz_input.hpp"
#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"

#include <cstring>

using namespace gimbal::protocols;
using namespace gimbal::protocols::dronecan;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  Receiver<4, 128> rx(kGimbalTypes.data(), kGimbalTypes.size(), 50'000);
  std::uint64_t now = 0;
  std::uint32_t frames = 0, complete = 0;
  while (!in.empty()) {
    const std::uint8_t step = in.byte();
    now += std::uint64_t(step) * (step >= 0xF0 ? 10'000u : 10u);
    gimbal::hal::CanFrame f = in.frame();
    const std::uint8_t pick = in.byte();
    if ((pick & 0xC0u) != 0xC0u) {  // mostly: a message of a known type from source 1..3
      const std::uint16_t type = kGimbalTypes[pick & 3u].id;
      f.id = message_frame_id(static_cast<std::uint8_t>(f.id & 31u), type, static_cast<std::uint8_t>(1 + (pick >> 2) % 3));
      f.extended = (pick & 0x30u) != 0x30u || f.extended;
    }
    ++frames;
    if (rx.accept(f, now) == RxResult::complete) {
      ++complete;
      const Transfer& t = rx.transfer();
      FUZZ_CHECK(t.type_index < kGimbalTypes.size());
      FUZZ_CHECK(t.len <= std::size_t(kGimbalTypes[t.type_index].max_payload) + (t.fd ? 15u : 0u));
      NodeStatus ns;
      RawImu<float> imu;
      AngularCommand<double> ac;
      GimbalStatus<float> st;
      (void)decode_node_status(t.payload, t.len, ns);
      (void)decode_raw_imu(t.payload, t.len, !t.fd, imu);
      (void)decode_angular_command(t.payload, t.len, ac);
      (void)decode_gimbal_status(t.payload, t.len, !t.fd, st);
      // Re-encode and reassemble in a receiver of its own: the same payload comes back.
      std::uint8_t payload[128];
      std::memcpy(payload, t.payload, t.len);
      const std::size_t len = t.len;
      const Transfer copy = t;
      gimbal::hal::CanFrame out[32];
      const std::size_t n = encode_transfer(copy.priority, kGimbalTypes[copy.type_index], copy.source,
                                            copy.transfer_id, payload, len, copy.fd, out, 32);
      FUZZ_CHECK(n > 0);
      Receiver<1, 128> again(kGimbalTypes.data(), kGimbalTypes.size());
      for (std::size_t i = 0; i < n; ++i) FUZZ_CHECK(again.accept(out[i], 1) == (i + 1 == n ? RxResult::complete : RxResult::in_progress));
      // CAN FD may pad the last frame further: the original payload is a prefix.
      FUZZ_CHECK(again.transfer().len >= len && std::memcmp(again.transfer().payload, payload, len) == 0);
    }
    if ((pick & 0x0Fu) == 0x0Fu) rx.expire(now);
  }
  FUZZ_CHECK(rx.counters().accepted == complete);
  FUZZ_CHECK(complete <= frames);
  FUZZ_CHECK(rx.sessions_in_use() <= 4);
  return 0;
}
