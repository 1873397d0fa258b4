// Strict TOML reading shared by the host's file formats (toml_reader.hpp).
#include "host/toml_reader.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace gimbal::host::toml_read {

std::string message(const std::string& file, const toml::source_region& where, const std::string& key,
                    const std::string& why) {
  std::ostringstream s;
  s << file << ':' << where.begin.line << ": " << key << ": " << why;
  return s.str();
}

toml::table parse(const std::string& text, const std::string& file) {
  try {
    return toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << file << ':' << e.source().begin.line << ": TOML syntax: " << e.description();
    throw Error(s.str());
  }
}

std::string read_file(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw Error(path + ": is a directory, not a " + what + " file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the " + what + " file");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error(path + ": cannot read the " + what + " file");
  return s.str();
}

void Reader::fail(const toml::node* node, const std::string& key, const std::string& why) const {
  const toml::source_region& src = node != nullptr ? node->source() : table_->source();
  throw Error(message(*file_, src, full(key), why));
}

void Reader::error(const toml::node* node, const std::string& key, const std::string& why) const {
  if (diagnostics_ == nullptr) fail(node, key, why);
  const toml::source_region& src = node != nullptr ? node->source() : table_->source();
  diagnostics_->errors.push_back(message(*file_, src, full(key), why));
}

int Reader::line_of(const std::string& key) const {
  const toml::node* n = table_->get(key);
  return int((n != nullptr ? n->source() : table_->source()).begin.line);
}

std::optional<double> Reader::as_number(const toml::node* n, const std::string& key, double lo, double hi,
                                        bool lo_open) const {
  if (n == nullptr || !(n->is_integer() || n->is_floating_point())) {
    error(n, key, "must be a number");
    return std::nullopt;
  }
  const double v = *n->value<double>();
  if (!std::isfinite(v)) {
    error(n, key, "must be finite");
    return std::nullopt;
  }
  if (v < lo || (lo_open && v <= lo) || v > hi) {
    std::ostringstream s;
    s << "must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "] (got " << v << ")";
    error(n, key, s.str());
    return std::nullopt;
  }
  return v;
}

double Reader::number(const std::string& key, double def, double lo, double hi, bool lo_open) {
  const toml::node* n = get(key);
  if (n == nullptr) return def;
  return as_number(n, key, lo, hi, lo_open).value_or(def);
}

std::int64_t Reader::integer(const std::string& key, std::int64_t def, std::int64_t lo, std::int64_t hi) {
  const toml::node* n = get(key);
  if (n == nullptr) return def;
  const auto v = n->value<std::int64_t>();
  if (!n->is_integer() || !v) {
    error(n, key, "must be an integer");
    return def;
  }
  if (*v < lo || *v > hi) {
    error(n, key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " + std::to_string(*v) + ")");
    return def;
  }
  return *v;
}

bool Reader::boolean(const std::string& key, bool def) {
  const toml::node* n = get(key);
  if (n == nullptr) return def;
  if (!n->is_boolean()) {
    error(n, key, "must be true or false");
    return def;
  }
  return *n->value<bool>();
}

std::string Reader::string(const std::string& key, const std::string& def) {
  const toml::node* n = get(key);
  if (n == nullptr) return def;
  if (!n->is_string()) {
    error(n, key, "must be a string");
    return def;
  }
  return *n->value<std::string>();
}

std::string Reader::choice(const std::string& key, const std::string& def, std::initializer_list<const char*> allowed) {
  const toml::node* n = get(key);
  if (n != nullptr && !n->is_string()) {
    error(n, key, "must be a string");
    return def;
  }
  const std::string v = string(key, def);
  for (const char* a : allowed)
    if (v == a) return v;
  std::string list;
  for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
  error(n, key, "must be one of " + list + " (got \"" + v + "\")");
  return def;
}

std::optional<std::vector<double>> Reader::number_list(const std::string& key, double lo, double hi, bool lo_open) {
  const toml::node* n = get(key);
  if (n == nullptr) return std::nullopt;
  const toml::array* a = n->as_array();
  if (a == nullptr) {
    error(n, key, "must be an array of numbers");
    return std::nullopt;
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const auto v = as_number(a->get(i), key + "[" + std::to_string(i) + "]", lo, hi, lo_open);
    if (!v) return std::nullopt;
    out.push_back(*v);
  }
  return out;
}

std::optional<std::vector<std::int64_t>> Reader::integer_list(const std::string& key, std::int64_t lo, std::int64_t hi) {
  const toml::node* n = get(key);
  if (n == nullptr) return std::nullopt;
  const toml::array* a = n->as_array();
  if (a == nullptr) {
    error(n, key, "must be an array of integers");
    return std::nullopt;
  }
  std::vector<std::int64_t> out;
  bool ok = true;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::node* e = a->get(i);
    const std::string k = key + "[" + std::to_string(i) + "]";
    const auto v = e->value<std::int64_t>();
    if (!e->is_integer() || !v) {
      error(e, k, "must be an integer");
      ok = false;
    } else if (*v < lo || *v > hi) {
      error(e, k, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " + std::to_string(*v) + ")");
      ok = false;
    } else {
      out.push_back(*v);
    }
  }
  if (!ok) return std::nullopt;
  return out;
}

std::optional<std::vector<std::string>> Reader::strings(const std::string& key) {
  const toml::node* n = get(key);
  if (n == nullptr) return std::nullopt;
  const toml::array* a = n->as_array();
  if (a == nullptr) {
    error(n, key, "must be an array of strings");
    return std::nullopt;
  }
  std::vector<std::string> v;
  for (const auto& e : *a) {
    if (!e.is_string()) {
      error(&e, key, "must be an array of strings");
      return std::nullopt;
    }
    v.push_back(*e.value<std::string>());
  }
  return v;
}

std::optional<Reader> Reader::table(const std::string& key) {
  const toml::node* n = get(key);
  if (n == nullptr) return std::nullopt;
  if (!n->is_table()) {
    error(n, key, "must be a table ([" + full(key) + "])");
    return std::nullopt;
  }
  return Reader(*n->as_table(), full(key), *file_, diagnostics_);
}

std::vector<Reader> Reader::tables(const std::string& key) {
  const toml::node* n = get(key);
  std::vector<Reader> out;
  if (n == nullptr) return out;
  const toml::array* a = n->as_array();
  if (a == nullptr || !a->is_array_of_tables()) {
    error(n, key, "must be an array of tables ([[" + full(key) + "]])");
    return out;
  }
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::node* e = a->get(i);
    const toml::table* t = e != nullptr ? e->as_table() : nullptr;
    if (t == nullptr) {
      error(e, key, "must be an array of tables");
      continue;
    }
    out.emplace_back(*t, full(key) + "[" + std::to_string(i) + "]", *file_, diagnostics_);
  }
  return out;
}

void Reader::finish(const std::string& hint) const {
  for (const auto& [k, v] : *table_) {
    const std::string key(k.str());
    if (used_.count(key) == 0) error(&v, key, hint.empty() ? "unknown key" : "unknown key (" + hint + ")");
  }
}

}  // namespace gimbal::host::toml_read
