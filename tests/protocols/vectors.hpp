// Reads the known-answer vectors of tests/protocols/vectors/ (README.md there says where they
// come from): the DroneCAN transfers of libcanard and pydronecan, and the lines of misc.txt.
#pragma once

#include "can_frame.hpp"

#include <cstdint>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace vectors {

inline std::string path(const std::string& name) { return std::string(GIMBAL_SOURCE_DIR) + "/tests/protocols/vectors/" + name; }

inline std::vector<std::string> lines(const std::string& name) {
  std::ifstream in(path(name));
  if (!in) throw std::runtime_error("cannot open " + path(name));
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

/// "D2 04 00" -> {0xD2, 0x04, 0x00}.
inline std::vector<std::uint8_t> hex_bytes(const std::string& text) {
  std::istringstream s(text);
  std::vector<std::uint8_t> out;
  for (std::string b; s >> b;) out.push_back(static_cast<std::uint8_t>(std::stoul(b, nullptr, 16)));
  return out;
}

/// One DroneCAN transfer of a vector file: "=== V<k> <name...>", its payload and frames.
struct Transfer {
  std::string tag;   ///< "V1"
  std::string head;  ///< the rest of the "===" line
  std::vector<std::uint8_t> payload;
  std::vector<gimbal::hal::CanFrame> frames;
  std::vector<std::string> rx_lines;  ///< "[rx decode] ..." lines (libcanard's receiver)
};

inline std::vector<Transfer> dronecan_transfers(const std::string& name) {
  static const std::regex head(R"(^=== (V\d+) (.*)$)");
  static const std::regex payload(R"(payload(?: \(\d+ bytes\))?:? ([0-9A-Fa-f ]+)$)");
  static const std::regex frame(R"(^\s*frame (\d+): id=0x([0-9A-Fa-f]+)\s+dlc=(\d+)\s+data: ([0-9A-Fa-f ]+)$)");
  std::vector<Transfer> out;
  for (const std::string& l : lines(name)) {
    std::smatch m;
    if (std::regex_match(l, m, head)) {
      out.push_back(Transfer{m[1], m[2], {}, {}, {}});
      if (std::regex_search(l, m, payload)) out.back().payload = hex_bytes(m[1]);
    } else if (out.empty()) {
      continue;
    } else if (std::regex_match(l, m, frame)) {
      gimbal::hal::CanFrame f;
      f.id = static_cast<std::uint32_t>(std::stoul(m[2], nullptr, 16));
      f.extended = true;
      const auto data = hex_bytes(m[4]);
      f.len = static_cast<std::uint8_t>(std::stoul(m[3]));
      if (data.size() != f.len) throw std::runtime_error("dlc and data disagree in " + l);
      for (std::size_t i = 0; i < data.size(); ++i) f.data[i] = data[i];
      out.back().frames.push_back(f);
    } else if (std::regex_search(l, m, payload)) {
      out.back().payload = hex_bytes(m[1]);
    } else if (l.find("[rx decode]") != std::string::npos) {
      out.back().rx_lines.push_back(l);
    }
  }
  return out;
}

/// The lines of misc.txt that match re, with their captures.
inline std::vector<std::smatch> misc_matches(const std::string& re) {
  static const std::vector<std::string> misc = lines("misc.txt");
  const std::regex r(re);
  std::vector<std::smatch> out;
  for (const std::string& l : misc) {
    std::smatch m;
    if (std::regex_match(l, m, r)) out.push_back(m);
  }
  return out;
}

}  // namespace vectors
