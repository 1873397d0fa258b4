// DSDL (UAVCAN v0 / DroneCAN) bit-level serialization: fields packed with no alignment, bits
// filled from the most significant bit of each byte; a scalar of more than 8 bits goes in
// little-endian byte order, its last partial byte left-aligned. The specification's example
// (uint12 0xEDA, int3 -1, int4 -5, int2 -1, uint4 8) is DA EF 7C 00.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gimbal::protocols::dronecan {

/// Writes fields into a fixed buffer. A write past the end sets overflow() and writes nothing.
class BitWriter {
 public:
  BitWriter(std::uint8_t* buffer, std::size_t capacity) : buf_(buffer), capacity_bits_(capacity * 8) {
    for (std::size_t i = 0; i < capacity; ++i) buf_[i] = 0;
  }

  /// The low `bits` bits (1..64) of value.
  void write(std::uint64_t value, unsigned bits) {
    if (bits == 0 || bits > 64 || overflow_ || pos_ + bits > capacity_bits_) {
      overflow_ = true;
      return;
    }
    if (bits < 64) value &= (std::uint64_t(1) << bits) - 1;
    // Little-endian bytes; within the last partial byte the bits are left-aligned.
    unsigned left = bits;
    while (left > 0) {
      const unsigned n = left >= 8 ? 8 : left;
      put(static_cast<std::uint8_t>(value & ((1u << n) - 1u)), n);
      value >>= 8;
      left -= n;
    }
  }
  void write_signed(std::int64_t value, unsigned bits) { write(static_cast<std::uint64_t>(value), bits); }

  std::size_t bit_length() const { return pos_; }
  std::size_t byte_length() const { return (pos_ + 7) / 8; }
  bool overflow() const { return overflow_; }

 private:
  /// The n (1..8) low bits of v at the current position, most significant first.
  void put(std::uint8_t v, unsigned n) {
    const std::size_t b = pos_ / 8;
    const unsigned o = static_cast<unsigned>(pos_ % 8);
    if (o + n <= 8) {
      buf_[b] = static_cast<std::uint8_t>(buf_[b] | (v << (8 - o - n)));
    } else {  // straddles two bytes
      buf_[b] = static_cast<std::uint8_t>(buf_[b] | (v >> (o + n - 8)));
      buf_[b + 1] = static_cast<std::uint8_t>(buf_[b + 1] | (v << (16 - o - n)));
    }
    pos_ += n;
  }
  std::uint8_t* buf_;
  std::size_t capacity_bits_;
  std::size_t pos_ = 0;
  bool overflow_ = false;
};

/// Reads fields from a payload. A read past the end returns false and sets truncated().
class BitReader {
 public:
  BitReader(const std::uint8_t* payload, std::size_t len) : buf_(payload), len_bits_(len * 8) {}

  bool read(unsigned bits, std::uint64_t& value) {
    if (bits == 0 || bits > 64 || pos_ + bits > len_bits_) {
      truncated_ = true;
      return false;
    }
    value = 0;
    for (unsigned done = 0; done < bits; done += 8) {
      const unsigned n = bits - done >= 8 ? 8 : bits - done;
      value |= std::uint64_t(get(n)) << done;
    }
    return true;
  }
  bool read_signed(unsigned bits, std::int64_t& value) {
    std::uint64_t u = 0;
    if (!read(bits, u)) return false;
    if (bits < 64 && (u & (std::uint64_t(1) << (bits - 1))) != 0) u |= ~((std::uint64_t(1) << bits) - 1);
    value = static_cast<std::int64_t>(u);
    return true;
  }
  std::size_t remaining_bits() const { return len_bits_ - pos_; }
  bool truncated() const { return truncated_; }

 private:
  /// The next n (1..8) bits, most significant first, right-aligned; the caller checked the length.
  std::uint32_t get(unsigned n) {
    const std::size_t b = pos_ / 8;
    const unsigned o = static_cast<unsigned>(pos_ % 8);
    std::uint32_t window = std::uint32_t(buf_[b]) << 8;
    if (o + n > 8) window |= buf_[b + 1];  // inside the payload: o + n > 8 means bit pos_ + n - 1 is in byte b + 1
    pos_ += n;
    return (window >> (16 - o - n)) & ((1u << n) - 1u);
  }
  const std::uint8_t* buf_;
  std::size_t len_bits_;
  std::size_t pos_ = 0;
  bool truncated_ = false;
};

/// Bits of the length prefix of a dynamic array of at most max items: ceil(log2(max + 1)).
constexpr unsigned array_length_bits(unsigned max) {
  unsigned bits = 0;
  while ((1u << bits) < max + 1) ++bits;
  return bits;
}

}  // namespace gimbal::protocols::dronecan
