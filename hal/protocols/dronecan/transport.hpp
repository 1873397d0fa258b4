// DroneCAN (UAVCAN v0) transport over CAN and CAN FD: 29-bit frame IDs, the tail byte, splitting
// a transfer into frames, and the receiver that reassembles them (fixed capacity, explicit time).
#pragma once

#include "../../can_frame.hpp"
#include "../reject.hpp"
#include "crc.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::protocols::dronecan {

/// The fields of a 29-bit DroneCAN frame ID.
struct FrameId {
  std::uint8_t priority = 16;       ///< 0 (highest) .. 31
  bool service = false;             ///< service (request/response) frame, else message
  std::uint16_t data_type_id = 0;   ///< message: 16 bits (anonymous: 2 bits); service: 8 bits
  std::uint8_t source = 0;          ///< source node 1..127; 0 = anonymous message
  bool request = false;             ///< service: request (else response)
  std::uint8_t destination = 0;     ///< service: destination node
  std::uint16_t discriminator = 0;  ///< anonymous message: 14-bit discriminator
  bool anonymous() const { return !service && source == 0; }
};

/// priority(5) << 24 | data_type_id(16) << 8 | 0 << 7 | source(7).
constexpr std::uint32_t message_frame_id(std::uint8_t priority, std::uint16_t data_type_id, std::uint8_t source) {
  return std::uint32_t(priority & 0x1Fu) << 24 | std::uint32_t(data_type_id) << 8 | (source & 0x7Fu);
}

/// priority << 24 | service_type_id(8) << 16 | request(1) << 15 | dest(7) << 8 | 1 << 7 | source.
constexpr std::uint32_t service_frame_id(std::uint8_t priority, std::uint8_t service_type_id, bool request,
                                         std::uint8_t destination, std::uint8_t source) {
  return std::uint32_t(priority & 0x1Fu) << 24 | std::uint32_t(service_type_id) << 16 | std::uint32_t(request) << 15 |
         std::uint32_t(destination & 0x7Fu) << 8 | 1u << 7 | (source & 0x7Fu);
}

constexpr FrameId parse_frame_id(std::uint32_t id) {
  FrameId f;
  f.priority = static_cast<std::uint8_t>((id >> 24) & 0x1Fu);
  f.service = ((id >> 7) & 1u) != 0;
  f.source = static_cast<std::uint8_t>(id & 0x7Fu);
  if (f.service) {
    f.data_type_id = static_cast<std::uint16_t>((id >> 16) & 0xFFu);
    f.request = ((id >> 15) & 1u) != 0;
    f.destination = static_cast<std::uint8_t>((id >> 8) & 0x7Fu);
  } else if (f.source == 0) {
    f.data_type_id = static_cast<std::uint16_t>((id >> 8) & 0x3u);
    f.discriminator = static_cast<std::uint16_t>((id >> 10) & 0x3FFFu);
  } else {
    f.data_type_id = static_cast<std::uint16_t>((id >> 8) & 0xFFFFu);
  }
  return f;
}

/// The last data byte of every frame: start << 7 | end << 6 | toggle << 5 | transfer_id(5).
struct Tail {
  bool start = true;
  bool end = true;
  bool toggle = false;
  std::uint8_t transfer_id = 0;
};
constexpr std::uint8_t tail_byte(const Tail& t) {
  return static_cast<std::uint8_t>(std::uint32_t(t.start) << 7 | std::uint32_t(t.end) << 6 |
                                   std::uint32_t(t.toggle) << 5 | (t.transfer_id & 0x1Fu));
}
constexpr Tail parse_tail(std::uint8_t b) {
  return Tail{(b & 0x80u) != 0, (b & 0x40u) != 0, (b & 0x20u) != 0, static_cast<std::uint8_t>(b & 0x1Fu)};
}

/// What a data type needs on the wire: its ID, its signature (seeds the CRC) and the largest
/// payload it can have.
struct DataType {
  std::uint16_t id = 0;
  std::uint64_t signature = 0;
  std::uint16_t max_payload = 0;
};

/// Frames a transfer of `len` payload bytes takes: 1 when it fits a single frame (7 bytes
/// classic, 63 CAN FD), else ceil((len + 2) / per-frame) with the 2-byte CRC in front.
constexpr std::size_t frames_needed(std::size_t len, bool fd) {
  const std::size_t per_frame = fd ? 63 : 7;
  return len <= per_frame ? 1 : (len + 2 + per_frame - 1) / per_frame;
}

/// Splits a message transfer into frames (message frame ID, tail bytes, CRC for multi-frame
/// transfers). CAN FD frames are padded with zeros before the tail byte up to the next FD
/// length; every frame but the last is full (8 or 64 bytes). Returns the number of frames written, 0 if they do not fit `capacity`.
inline std::size_t encode_transfer(std::uint8_t priority, const DataType& type, std::uint8_t source,
                                   std::uint8_t transfer_id, const std::uint8_t* payload, std::size_t len, bool fd,
                                   hal::CanFrame* out, std::size_t capacity) {
  const std::size_t n = frames_needed(len, fd);
  if (n > capacity || source == 0 || source > 127) return 0;
  const std::size_t per_frame = fd ? 63 : 7;
  const std::uint32_t id = message_frame_id(priority, type.id, source);
  // The byte stream: [crc lo, crc hi,] payload. On CAN FD the zero padding of the last frame
  // is part of the stream, and so of the CRC (libcanard's calculateCRC does the same).
  const std::size_t stream_len = n == 1 ? len : len + 2;
  std::uint16_t crc = crc_add(crc_seed(type.signature), payload, len);
  if (fd && n > 1) {
    const std::size_t last = stream_len - per_frame * (n - 1);
    for (std::size_t i = last + 1; i < hal::fd_length_for(last + 1); ++i) crc = crc_add(crc, std::uint8_t{0});
  }
  auto stream_byte = [&](std::size_t i) -> std::uint8_t {
    if (n == 1) return payload[i];
    if (i == 0) return static_cast<std::uint8_t>(crc);
    if (i == 1) return static_cast<std::uint8_t>(crc >> 8);
    return payload[i - 2];
  };
  std::size_t pos = 0;
  for (std::size_t k = 0; k < n; ++k) {
    hal::CanFrame& f = out[k];
    f = hal::CanFrame{};
    f.id = id;
    f.extended = true;
    f.fd = fd;
    const std::size_t chunk = stream_len - pos < per_frame ? stream_len - pos : per_frame;
    for (std::size_t i = 0; i < chunk; ++i) f.data[i] = stream_byte(pos + i);
    pos += chunk;
    const std::size_t frame_len = fd ? hal::fd_length_for(chunk + 1) : chunk + 1;
    f.len = static_cast<std::uint8_t>(frame_len);
    f.data[frame_len - 1] = tail_byte(Tail{k == 0, k == n - 1, (k % 2) == 1, static_cast<std::uint8_t>(transfer_id & 0x1Fu)});
  }
  return n;
}

/// A completed transfer: its payload stays valid until the receiver's next accept().
struct Transfer {
  std::uint16_t data_type_id = 0;
  std::size_t type_index = 0;  ///< index into the receiver's type table
  std::uint8_t source = 0;
  std::uint8_t transfer_id = 0;
  std::uint8_t priority = 0;
  bool fd = false;              ///< came in CAN FD frames (no tail array optimisation)
  std::uint64_t timestamp_us = 0;  ///< time of its first frame
  const std::uint8_t* payload = nullptr;
  std::size_t len = 0;
};

enum class RxResult : std::uint8_t { rejected, in_progress, complete };

/// Reassembles message transfers of known data types from up to `Sessions` (data type,
/// source) pairs at once, each up to `MaxPayload` bytes. No heap, no clock: every call takes
/// the frame's reception time.
///
/// Per session it tracks the transfer ID and toggle bit. A start frame opens a transfer when
/// the session is new or silent for longer than the timeout, or when its transfer ID is newer
/// than the last one (forward distance 1..16 modulo 32); a repeated or older ID is
/// stale_transfer_id. A newer start frame while a transfer is open abandons it
/// (incomplete_transfer). Continuation frames must carry the open transfer's ID and the
/// alternating toggle (else unexpected_transfer_id / toggle_error: the frame is dropped, the
/// transfer stays open, so a repeated frame is harmless and a lost one shows as bad_crc).
/// A transfer that is not finished within the timeout of its first frame is timed_out.
template <std::size_t Sessions, std::size_t MaxPayload> class Receiver {
 public:
  /// The spec's transfer-ID timeout.
  static constexpr std::uint64_t kDefaultTimeoutUs = 2'000'000;

  /// types: the data types to accept (the table must outlive the receiver).
  Receiver(const DataType* types, std::size_t type_count, std::uint64_t timeout_us = kDefaultTimeoutUs)
      : types_(types), type_count_(type_count), timeout_us_(timeout_us) {}

  /// Takes one frame received at now_us. complete: transfer() holds the result.
  RxResult accept(const hal::CanFrame& f, std::uint64_t now_us) {
    done_ = false;
    last_ = accept_frame(f, now_us);
    if (last_ == Reject::none) return done_ ? RxResult::complete : RxResult::in_progress;
    counters_.count(last_);
    return RxResult::rejected;
  }

  /// Ends every open transfer older than the timeout (counted timed_out); call it now and then
  /// when frames may stop arriving, e.g. once per control tick.
  void expire(std::uint64_t now_us) {
    for (Session& s : sessions_)
      if (s.used && expired(s, now_us)) release(s);
  }

  const Transfer& transfer() const { return transfer_; }
  Reject last_reject() const { return last_; }
  /// accepted counts completed transfers; rejected, per reason, frames (and transfers for
  /// bad_crc, incomplete_transfer, timed_out, too_long).
  const RejectCounters& counters() const { return counters_; }
  std::size_t sessions_in_use() const {
    std::size_t n = 0;
    for (const Session& s : sessions_) n += s.used ? 1 : 0;
    return n;
  }

 private:
  struct Session {
    bool used = false;
    bool open = false;  ///< a multi-frame transfer is in progress
    std::uint16_t data_type_id = 0;
    std::uint8_t source = 0;
    std::uint8_t transfer_id = 0;  ///< of the open or last started transfer
    bool next_toggle = false;
    bool fd = false;
    std::uint8_t priority = 0;
    std::uint64_t started_us = 0;  ///< first frame of the open or last transfer
    std::uint64_t last_us = 0;     ///< last accepted frame
    std::uint16_t crc = 0;         ///< running CRC over the received payload
    std::uint16_t expected_crc = 0;
    std::size_t stream_len = 0;    ///< bytes of the byte stream so far (CRC included)
    std::size_t type_index = 0;
    std::array<std::uint8_t, MaxPayload> payload{};
  };

  static constexpr std::uint64_t elapsed(std::uint64_t since, std::uint64_t now) { return now > since ? now - since : 0; }
  bool expired(const Session& s, std::uint64_t now) const {
    return elapsed(s.open ? s.started_us : s.last_us, now) > timeout_us_;
  }
  void release(Session& s) {
    if (s.open) counters_.count(Reject::timed_out);
    s = Session{};
  }

  /// The most payload bytes a transfer of type may carry: CAN FD frames add up to 15 bytes of
  /// padding (the gap between FD lengths 48 and 64 is the largest).
  static constexpr std::size_t payload_limit(const DataType& type, bool fd) {
    const std::size_t n = std::size_t(type.max_payload) + (fd ? 15u : 0u);
    return n < MaxPayload ? n : MaxPayload;
  }

  Reject accept_frame(const hal::CanFrame& f, std::uint64_t now) {
    if (!hal::is_well_formed(f)) return Reject::malformed_frame;
    if (!f.extended) return Reject::wrong_format;
    if (f.rtr) return Reject::remote_frame;
    if (f.len < 1) return Reject::wrong_length;
    const FrameId id = parse_frame_id(f.id);
    if (id.service || id.anonymous()) return Reject::unsupported;
    std::size_t type_index = type_count_;
    for (std::size_t i = 0; i < type_count_; ++i)
      if (types_[i].id == id.data_type_id) type_index = i;
    if (type_index == type_count_) return Reject::unknown_type;
    const DataType& type = types_[type_index];
    const Tail tail = parse_tail(f.data[f.len - 1]);
    const std::size_t data_len = f.len - 1u;

    if (tail.start && tail.end) {  // single frame: no CRC
      if (tail.toggle) return Reject::toggle_error;
      if (data_len > payload_limit(type, f.fd)) return Reject::too_long;
      Session* s = find_or_open(id, now);
      if (s == nullptr) return Reject::no_session;
      if (const Reject r = admit_start(*s, tail.transfer_id, now); r != Reject::none) return r;
      start(*s, id, type_index, tail, f.fd, now);
      for (std::size_t i = 0; i < data_len; ++i) s->payload[i] = f.data[i];
      return finish(*s, data_len);
    }

    // Multi-frame: every frame but the last is full (8 bytes classic, 64 CAN FD), so the
    // padding of a CAN FD transfer is in its last frame only.
    if (!tail.end && f.len != (f.fd ? 64 : 8)) return Reject::wrong_length;
    if (tail.start) {
      if (data_len < 2) return Reject::wrong_length;
      if (tail.toggle) return Reject::toggle_error;
      Session* s = find_or_open(id, now);
      if (s == nullptr) return Reject::no_session;
      if (const Reject r = admit_start(*s, tail.transfer_id, now); r != Reject::none) return r;
      start(*s, id, type_index, tail, f.fd, now);
      s->open = true;
      s->next_toggle = true;
      s->expected_crc = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
      s->crc = crc_seed(type.signature);
      s->stream_len = 2;
      return append(*s, type, f.data.data() + 2, data_len - 2);
    }

    Session* s = find(id);
    if (s == nullptr || !s->open) return Reject::missed_start;
    if (expired(*s, now)) {
      release(*s);
      return Reject::missed_start;
    }
    if (tail.transfer_id != s->transfer_id) return Reject::unexpected_transfer_id;
    if (tail.toggle != s->next_toggle) return Reject::toggle_error;
    if (f.fd != s->fd) return Reject::wrong_format;
    s->next_toggle = !s->next_toggle;
    s->last_us = now;
    if (const Reject r = append(*s, type, f.data.data(), data_len); r != Reject::none) return r;
    if (!tail.end) return Reject::none;
    const std::size_t len = s->stream_len - 2;
    s->open = false;
    if (s->crc != s->expected_crc) return Reject::bad_crc;
    return finish(*s, len);
  }

  /// Whether a start frame with transfer ID tid may open a transfer in s.
  Reject admit_start(Session& s, std::uint8_t tid, std::uint64_t now) {
    if (!s.used) return Reject::none;
    if (expired(s, now)) {
      if (s.open) counters_.count(Reject::timed_out);
      s.open = false;
      return Reject::none;
    }
    const unsigned distance = (tid - s.transfer_id) & 0x1Fu;
    if (distance == 0 || distance > 16) return Reject::stale_transfer_id;
    if (s.open) counters_.count(Reject::incomplete_transfer);
    s.open = false;
    return Reject::none;
  }

  void start(Session& s, const FrameId& id, std::size_t type_index, const Tail& tail, bool fd, std::uint64_t now) {
    s.used = true;
    s.data_type_id = id.data_type_id;
    s.source = id.source;
    s.transfer_id = tail.transfer_id;
    s.priority = id.priority;
    s.type_index = type_index;
    s.fd = fd;
    s.started_us = now;
    s.last_us = now;
    s.stream_len = 0;
  }

  Reject append(Session& s, const DataType& type, const std::uint8_t* p, std::size_t n) {
    const std::size_t len = s.stream_len - 2;
    if (len + n > payload_limit(type, s.fd)) {
      s.open = false;
      return Reject::too_long;
    }
    for (std::size_t i = 0; i < n; ++i) s.payload[len + i] = p[i];
    s.crc = crc_add(s.crc, p, n);
    s.stream_len += n;
    return Reject::none;
  }

  Reject finish(Session& s, std::size_t len) {
    transfer_ = Transfer{s.data_type_id, s.type_index, s.source, s.transfer_id, s.priority, s.fd,
                         s.started_us, s.payload.data(), len};
    done_ = true;
    counters_.count(Reject::none);
    return Reject::none;
  }

  Session* find(const FrameId& id) {
    for (Session& s : sessions_)
      if (s.used && s.data_type_id == id.data_type_id && s.source == id.source) return &s;
    return nullptr;
  }

  /// The session of (type, source), or a free one (a session silent beyond the timeout is
  /// reused), or nullptr when all are busy.
  Session* find_or_open(const FrameId& id, std::uint64_t now) {
    if (Session* s = find(id)) return s;
    for (Session& s : sessions_)
      if (!s.used) return &s;
    for (Session& s : sessions_)
      if (expired(s, now)) {
        release(s);
        return &s;
      }
    return nullptr;
  }

  const DataType* types_;
  std::size_t type_count_;
  std::uint64_t timeout_us_;
  std::array<Session, Sessions> sessions_{};
  Transfer transfer_{};
  Reject last_ = Reject::none;
  bool done_ = false;
  RejectCounters counters_{};
};

}  // namespace gimbal::protocols::dronecan
