// Why a codec refused a frame, and the counters a decoder keeps of it. Shared by every
// protocol in hal/protocols/ so that one summary (the CLI's, a health report) names them alike.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::protocols {

/// The reason a frame (or a DroneCAN transfer) was not accepted. `none` means accepted.
enum class Reject : std::uint8_t {
  none = 0,
  malformed_frame,         ///< the CanFrame itself is inconsistent (ID too wide, bad length)
  wrong_format,            ///< standard where extended is expected (or the reverse), or CAN FD where classic is
  remote_frame,            ///< a remote (RTR) frame where data is expected
  wrong_length,            ///< the data length does not fit the message
  unknown_id,              ///< no message of this protocol has this arbitration ID / command
  unknown_node,            ///< the frame names a motor / node that is not configured
  out_of_range,            ///< a field holds a value its specification does not define
  not_finite,              ///< a floating-point field is NaN or infinite
  truncated,               ///< the payload ends before the message does
  too_long,                ///< the payload (or transfer) exceeds the message's (or buffer's) maximum
  missed_start,            ///< DroneCAN: a continuation frame without its start frame
  unexpected_transfer_id,  ///< DroneCAN: a continuation frame of another transfer
  toggle_error,            ///< DroneCAN: the toggle bit does not alternate (repeated or lost frame)
  bad_crc,                 ///< DroneCAN: the transfer CRC does not match
  stale_transfer_id,       ///< DroneCAN: the transfer ID repeats or is older than the last one
  incomplete_transfer,     ///< DroneCAN: a transfer abandoned for a newer one before its end frame
  timed_out,               ///< DroneCAN: a transfer whose frames did not all arrive within the timeout
  no_session,              ///< DroneCAN: every reassembly slot is busy
  unknown_type,            ///< DroneCAN: a data type this receiver does not know
  unsupported,             ///< DroneCAN: service or anonymous transfers (not handled by this receiver)
};

inline constexpr std::size_t kRejectCount = static_cast<std::size_t>(Reject::unsupported) + 1;

/// The snake_case name of a reason ("bad_crc"), as the CLI and the docs print it.
constexpr const char* reject_name(Reject r) {
  constexpr const char* names[kRejectCount] = {
      "none",          "malformed_frame",   "wrong_format",        "remote_frame",
      "wrong_length",  "unknown_id",        "unknown_node",        "out_of_range",
      "not_finite",    "truncated",         "too_long",            "missed_start",
      "unexpected_transfer_id", "toggle_error", "bad_crc",         "stale_transfer_id",
      "incomplete_transfer", "timed_out",   "no_session",          "unknown_type",
      "unsupported"};
  const auto i = static_cast<std::size_t>(r);
  return i < kRejectCount ? names[i] : "?";
}

/// Counters of one decoder: how many frames (or transfers) it accepted and, per reason, how
/// many it refused. Plain data; counters saturate instead of wrapping.
struct RejectCounters {
  std::uint32_t accepted = 0;
  std::array<std::uint32_t, kRejectCount> rejected{};

  /// Counts r (Reject::none counts as accepted) and returns it.
  constexpr Reject count(Reject r) {
    std::uint32_t& c = r == Reject::none ? accepted : rejected[static_cast<std::size_t>(r)];
    if (c != UINT32_MAX) ++c;
    return r;
  }
  constexpr std::uint32_t operator[](Reject r) const {
    return r == Reject::none ? accepted : rejected[static_cast<std::size_t>(r)];
  }
  /// All refusals, whatever the reason.
  constexpr std::uint32_t total_rejected() const {
    std::uint32_t n = 0;
    for (const std::uint32_t c : rejected) n += c;
    return n;
  }
};

}  // namespace gimbal::protocols
