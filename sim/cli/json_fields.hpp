// Reading and writing the JSON-lines protocol of the `gimbal` subcommands: checked access
// to named fields (errors name the field, e.g. 'base.twist' or 'q[2]') and Eigen <-> JSON.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <initializer_list>
#include <stdexcept>
#include <string>

namespace gimbal::cli {

/// A field of an input line that cannot be used; field() is its dotted path ("base.twist",
/// "q[2]"), what() the reason ("expected an array of 6 numbers, got 5").
class FieldError : public std::runtime_error {
 public:
  FieldError(std::string field, const std::string& why) : std::runtime_error(why), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

/// "a string", "null", "an object", "an array of 5", "a boolean", "a number".
std::string describe(const nlohmann::json& j);

/// A key as messages show it: itself when it is a non-empty run of letters, digits and '_';
/// otherwise JSON-escaped in double quotes, ASCII only ("\"a\\nb\"", "\"\\u0000\"", "\"\"").
std::string key_text(const std::string& key);

/// The member path of key in the object at prefix: "twist" in "base" -> "base.twist"; a key
/// that is not plain is shown by key_text: base."\u0000x".
std::string field_path(const std::string& prefix, const std::string& key);

/// message with each control character (newline, NUL, ...) and each byte that is not part of
/// well-formed UTF-8 as \xNN: one line of valid text. Valid UTF-8 is kept as it is.
std::string one_line(const std::string& message);

/// Throws FieldError(field, "expected an object, got ...") unless j is an object.
void require_object(const nlohmann::json& j, const std::string& field);

/// Throws FieldError naming the first key of obj that is not among known (likely a typo).
void reject_unknown_keys(const nlohmann::json& obj, const std::string& prefix,
                         std::initializer_list<const char*> known);

/// Reads an array of exactly n finite numbers into out[0..n).
/// \throws FieldError "expected an array of n numbers, got m" (or "got a string", ...), or
///         for an element "expected a finite number, got ..." with field "name[k]".
void read_numbers(const nlohmann::json& j, const std::string& field, double* out, std::size_t n);

/// If obj has key, reads it into v (fixed-size Eigen vector) and returns true; else leaves v.
template <typename Vector>
bool read_optional(const nlohmann::json& obj, const char* key, const std::string& prefix, Vector& v) {
  const auto it = obj.find(key);
  if (it == obj.end()) return false;
  read_numbers(*it, field_path(prefix, key), v.data(), static_cast<std::size_t>(v.size()));
  return true;
}

/// A vector as a JSON array of numbers.
template <typename Derived> nlohmann::ordered_json vector_json(const Eigen::MatrixBase<Derived>& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  a.get_ref<nlohmann::ordered_json::array_t&>().reserve(static_cast<std::size_t>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(static_cast<double>(v(i)));
  return a;
}

/// A matrix as a JSON array of its rows.
template <typename Derived> nlohmann::ordered_json rows_json(const Eigen::MatrixBase<Derived>& m) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  a.get_ref<nlohmann::ordered_json::array_t&>().reserve(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) a.push_back(vector_json(m.row(r)));
  return a;
}

/// The text of an error of json::parse without nlohmann's "[json.exception.parse_error.101] parse
/// error at line 1, " prefix: "column 5: syntax error while parsing value - ...".
std::string parse_error_text(const nlohmann::json::exception& e);

/// True when line holds only whitespace.
bool blank(const std::string& line);

}  // namespace gimbal::cli
