// Compiles every codec template for float and double under the firmware flags (no exceptions,
// no RTTI, warnings as errors): a codec that stops being freestanding fails the build here.
#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"
#include "protocols/gm6020.hpp"
#include "protocols/mit.hpp"
#include "protocols/odrive.hpp"

namespace gimbal::protocols {

namespace mit {
template EncodeStatus encode_command<float>(std::uint16_t, const Command<float>&, const Limits<float>&, hal::CanFrame&);
template EncodeStatus encode_command<double>(std::uint16_t, const Command<double>&, const Limits<double>&, hal::CanFrame&);
template Reject decode_command<float>(const hal::CanFrame&, const Limits<float>&, Command<float>&, Special&);
template Reject decode_command<double>(const hal::CanFrame&, const Limits<double>&, Command<double>&, Special&);
template Reject decode_reply<float>(const hal::CanFrame&, Variant, const Limits<float>&, Reply<float>&);
template Reject decode_reply<double>(const hal::CanFrame&, Variant, const Limits<double>&, Reply<double>&);
template EncodeStatus encode_reply<float>(std::uint16_t, Variant, const Reply<float>&, const Limits<float>&, hal::CanFrame&);
template EncodeStatus encode_reply<double>(std::uint16_t, Variant, const Reply<double>&, const Limits<double>&, hal::CanFrame&);
template class Bus<float, 7>;
template class Bus<double, 7>;
}  // namespace mit

namespace gm6020 {
template Reject decode<float>(const hal::CanFrame&, Message<float>&);
template Reject decode<double>(const hal::CanFrame&, Message<double>&);
template void encode_feedback<float>(const Feedback<float>&, hal::CanFrame&);
template void encode_feedback<double>(const Feedback<double>&, hal::CanFrame&);
}  // namespace gm6020

namespace odrive {
template Reject decode<float>(const hal::CanFrame&, Message<float>&);
template Reject decode<double>(const hal::CanFrame&, Message<double>&);
template bool encode<float>(const Message<float>&, hal::CanFrame&);
template bool encode<double>(const Message<double>&, hal::CanFrame&);
}  // namespace odrive

namespace dronecan {
template class Receiver<16, 128>;
template std::size_t encode_raw_imu<float>(const RawImu<float>&, bool, std::uint8_t*, std::size_t);
template std::size_t encode_raw_imu<double>(const RawImu<double>&, bool, std::uint8_t*, std::size_t);
template Reject decode_raw_imu<float>(const std::uint8_t*, std::size_t, bool, RawImu<float>&);
template Reject decode_raw_imu<double>(const std::uint8_t*, std::size_t, bool, RawImu<double>&);
template std::size_t encode_angular_command<float>(const AngularCommand<float>&, std::uint8_t*, std::size_t);
template std::size_t encode_angular_command<double>(const AngularCommand<double>&, std::uint8_t*, std::size_t);
template Reject decode_angular_command<float>(const std::uint8_t*, std::size_t, AngularCommand<float>&);
template Reject decode_angular_command<double>(const std::uint8_t*, std::size_t, AngularCommand<double>&);
template std::size_t encode_gimbal_status<float>(const GimbalStatus<float>&, bool, std::uint8_t*, std::size_t);
template std::size_t encode_gimbal_status<double>(const GimbalStatus<double>&, bool, std::uint8_t*, std::size_t);
template Reject decode_gimbal_status<float>(const std::uint8_t*, std::size_t, bool, GimbalStatus<float>&);
template Reject decode_gimbal_status<double>(const std::uint8_t*, std::size_t, bool, GimbalStatus<double>&);
}  // namespace dronecan

}  // namespace gimbal::protocols
