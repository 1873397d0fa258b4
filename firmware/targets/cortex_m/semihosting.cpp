#include "semihosting.hpp"

#include "core/long_division.hpp"

namespace gimbal::semihosting {
namespace {

constexpr std::uint32_t kSysWrite0 = 0x04;
constexpr std::uint32_t kSysExit = 0x18;
constexpr std::uint32_t kApplicationExit = 0x20026;
constexpr std::uint32_t kRunTimeErrorUnknown = 0x20023;

std::uint32_t call(std::uint32_t op, const void* arg) {
  register std::uint32_t r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

}  // namespace

void write(const char* s) { call(kSysWrite0, s); }

void exit(int status) {
  // On AArch32 the parameter of SYS_EXIT is the reason code itself, not a block.
  call(kSysExit, reinterpret_cast<const void*>(status == 0 ? kApplicationExit : kRunTimeErrorUnknown));
  for (;;) {
  }
}

void Line::put(char c) {
  if (n_ + 1 < sizeof buf_) buf_[n_++] = c;
}

Line& Line::str(const char* s) {
  while (*s != '\0') put(*s++);
  return *this;
}

Line& Line::u64(std::uint64_t v) {
  char d[21];
  int k = 0;
  do {
    d[k++] = static_cast<char>('0' + long_divide(v, 10));
  } while (v != 0);
  while (k > 0) put(d[--k]);
  return *this;
}

Line& Line::i64(std::int64_t v) {
  if (v < 0) {
    put('-');
    return u64(static_cast<std::uint64_t>(-(v + 1)) + 1);
  }
  return u64(static_cast<std::uint64_t>(v));
}

Line& Line::fixed(float v, int decimals) {
  if (v != v) return str("nan");
  if (v < 0) {
    put('-');
    v = -v;
  }
  if (v > 1e18f) return str("inf");
  if (decimals < 0) decimals = 0;
  if (decimals > 9) decimals = 9;
  std::uint64_t scale = 1;
  for (int i = 0; i < decimals; ++i) scale *= 10;
  // Integer and fraction separately, so large values keep their integer digits.
  const auto ip = static_cast<std::uint64_t>(v);
  const float frac = v - static_cast<float>(ip);
  auto fp = static_cast<std::uint64_t>(frac * static_cast<float>(scale) + 0.5f);
  std::uint64_t ipart = ip;
  if (fp >= scale) {
    fp -= scale;
    ++ipart;
  }
  u64(ipart);
  if (decimals > 0) {
    put('.');
    for (std::uint64_t s = scale / 10; s > 0; s /= 10) put(static_cast<char>('0' + (fp / s) % 10));
  }
  return *this;
}

void Line::end() {
  put('\n');
  buf_[n_] = '\0';
  write(buf_);
  n_ = 0;
}

}  // namespace gimbal::semihosting
