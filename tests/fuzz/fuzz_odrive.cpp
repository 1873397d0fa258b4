// libFuzzer target: ODrive CANSimple (hal/protocols/odrive.hpp).
// Invariant: a decoded message encodes and decodes back to the same message.
#include "fuzz_input.hpp"
#include "protocols/odrive.hpp"

using namespace gimbal::protocols;

template <typename S> static bool same(const odrive::Message<S>& a, const odrive::Message<S>& b) {
  return a.node == b.node && a.cmd == b.cmd && a.request == b.request && a.axis_error == b.axis_error &&
         a.axis_state == b.axis_state && a.procedure_result == b.procedure_result &&
         a.trajectory_done == b.trajectory_done && a.active_errors == b.active_errors &&
         a.disarm_reason == b.disarm_reason && a.axis_requested_state == b.axis_requested_state &&
         a.pos_estimate == b.pos_estimate && a.vel_estimate == b.vel_estimate && a.control_mode == b.control_mode &&
         a.input_mode == b.input_mode && a.input_torque == b.input_torque &&
         a.fet_temperature == b.fet_temperature && a.motor_temperature == b.motor_temperature &&
         a.identify == b.identify;
}

template <typename S> static void check(const gimbal::hal::CanFrame& f) {
  odrive::Message<S> m;
  if (odrive::decode(f, m) != Reject::none) return;
  gimbal::hal::CanFrame g;
  FUZZ_CHECK(odrive::encode(m, g));
  FUZZ_CHECK(g.id == f.id);
  odrive::Message<S> b;
  FUZZ_CHECK(odrive::decode(g, b) == Reject::none);
  FUZZ_CHECK(same(m, b));
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  while (!in.empty()) {
    const gimbal::hal::CanFrame f = in.frame();
    check<float>(f);
    check<double>(f);
  }
  return 0;
}
