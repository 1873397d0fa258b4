#include "json_fields.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace gimbal::cli {

std::string describe(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::array: return std::to_string(j.size());
    case nlohmann::json::value_t::string: return "a string";
    case nlohmann::json::value_t::boolean: return "a boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float: {
      std::ostringstream os;
      os.precision(17);
      os << "the number " << j.get<double>();
      return os.str();
    }
    default: return j.type_name();
  }
}

std::string key_text(const std::string& key) {
  bool plain = !key.empty();
  for (const char c : key)
    plain = plain && (std::isalnum(static_cast<unsigned char>(c)) || c == '_');
  if (plain) return key;
  // JSON-escaped, ASCII only (control characters, quotes, NUL, non-ASCII as \uXXXX).
  return nlohmann::json(key).dump(-1, ' ', true, nlohmann::json::error_handler_t::replace);
}

std::string field_path(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key_text(key) : prefix + "." + key_text(key);
}

namespace {
// Length of the well-formed UTF-8 sequence at s[i] (RFC 3629: no overlong forms, no
// surrogates, nothing above U+10FFFF), or 0.
std::size_t utf8_sequence(const std::string& s, std::size_t i) {
  const auto at = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = at(i);
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // the second byte's range
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > s.size() || at(i + 1) < lo || at(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (at(i + k) < 0x80 || at(i + k) > 0xBF) return 0;
  return n;
}
}  // namespace

std::string one_line(const std::string& message) {
  std::string out;
  out.reserve(message.size());
  for (std::size_t i = 0; i < message.size();) {
    const auto u = static_cast<unsigned char>(message[i]);
    const std::size_t n = u < 0x80 ? 1 : utf8_sequence(message, i);
    if (u < 0x20 || u == 0x7f || n == 0) {
      // Control characters and bytes that are not UTF-8 (a file name, a broken input line)
      // as \xNN: one line of valid text on any terminal or log.
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(u));
      out += buf;
      ++i;
    } else {
      out.append(message, i, n);
      i += n;
    }
  }
  return out;
}

void require_object(const nlohmann::json& j, const std::string& field) {
  if (!j.is_object()) {
    const std::string got = j.is_array() ? "an array" : describe(j);
    throw FieldError(field, "expected an object, got " + got);
  }
}

void reject_unknown_keys(const nlohmann::json& obj, const std::string& prefix,
                         std::initializer_list<const char*> known) {
  for (const auto& item : obj.items()) {
    bool ok = false;
    for (const char* k : known) ok = ok || item.key() == k;
    if (ok) continue;
    std::string list;
    for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
    throw FieldError(field_path(prefix, item.key()), "unknown key (expected one of " + list + ")");
  }
}

void read_numbers(const nlohmann::json& j, const std::string& field, double* out, std::size_t n) {
  const std::string expected = "expected an array of " + std::to_string(n) + (n == 1 ? " number" : " numbers");
  if (!j.is_array() || j.size() != n) throw FieldError(field, expected + ", got " + describe(j));
  for (std::size_t k = 0; k < n; ++k) {
    const nlohmann::json& e = j[k];
    const std::string element = field + "[" + std::to_string(k) + "]";
    if (!e.is_number()) throw FieldError(element, "expected a number, got " + (e.is_array() ? "an array" : describe(e)));
    const double x = e.get<double>();
    if (!std::isfinite(x)) throw FieldError(element, "expected a finite number, got " + e.dump());
    out[k] = x;
  }
}

std::string parse_error_text(const nlohmann::json::exception& e) {
  std::string s = e.what();
  // "[json.exception.parse_error.101] parse error at line 1, column 5: syntax error ..."
  const auto bracket = s.find("] ");
  if (bracket != std::string::npos) s.erase(0, bracket + 2);
  const std::string at = "parse error at line 1, ";
  if (s.compare(0, at.size(), at) == 0) s.erase(0, at.size());
  return s;
}

bool blank(const std::string& line) {
  for (const char c : line)
    if (c != ' ' && c != '\t' && c != '\r' && c != '\n' && c != '\f' && c != '\v') return false;
  return true;
}

}  // namespace gimbal::cli
