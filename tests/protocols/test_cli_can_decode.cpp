// `gimbal can decode` (sim/cli/can_command.cpp): runs the built binary on candump logs made
// from the known-answer vectors (tests/protocols/vectors/) and checks the JSON it prints
// against the vectors' field values, the per-protocol options, the summary of what it could
// not decode, bad lines (file:line: reason) and the exit status.
#include "vectors.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

struct CliRun {
  int status = -1;
  std::vector<json> lines;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs `gimbal can decode LOG ARGS` on the given log text.
CliRun decode(const std::string& log, const std::string& args) {
  const fs::path dir = fs::temp_directory_path() / ("gimbal_can_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path in = dir / "bus.log", out = dir / "out.jsonl", err = dir / "err.txt";
  std::ofstream(in, std::ios::binary) << log;
  const std::string cmd = std::string(GIMBAL_CLI_EXE) + " can decode " + in.string() + " " + args + " > " +
                          out.string() + " 2> " + err.string();
  CliRun r;
  const int raw = std::system(cmd.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::istringstream lines(r.out);
  for (std::string l; std::getline(lines, l);) r.lines.push_back(json::parse(l));
  fs::remove_all(dir);
  return r;
}

/// A candump -l line for frame f at time t [us].
std::string candump(const gimbal::hal::CanFrame& f, long long t_us, const char* iface = "can0") {
  std::ostringstream s;
  s << '(' << t_us / 1000000 << '.' << std::setw(6) << std::setfill('0') << t_us % 1000000 << ") " << iface << ' '
    << std::uppercase << std::hex << std::setw(f.extended ? 8 : 3) << std::setfill('0') << f.id << (f.fd ? "##0" : "#");
  for (std::size_t i = 0; i < f.len; ++i) s << std::setw(2) << int(f.data[i]);
  s << '\n';
  return s.str();
}

std::string vector_log(const char* file, long long& t) {
  std::string log;
  for (const auto& tr : vectors::dronecan_transfers(file))
    for (const auto& f : tr.frames) log += candump(f, t += 250);
  return log;
}

TEST(CliCanDecode, DroneCanVectorsOfBothPeersDecodeToTheirFieldValues) {
  for (const char* file : {"dronecan_libcanard.txt", "dronecan_pydronecan.txt"}) {
    long long t = 1700000000000000;
    const CliRun r = decode(vector_log(file, t), "");
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(r.lines.size(), 3u) << r.out;
    const json& ns = r.lines[0];
    EXPECT_EQ(ns["type"], "uavcan.protocol.NodeStatus");
    EXPECT_EQ(ns["src"], 42);
    EXPECT_EQ(ns["tid"], 0);
    EXPECT_EQ(ns["prio"], 24);
    EXPECT_EQ(ns["uptime_sec"], 1234);
    EXPECT_EQ(ns["health"], 1);
    EXPECT_EQ(ns["mode"], 2);
    EXPECT_EQ(ns["sub_mode"], 0);
    EXPECT_EQ(ns["vendor_specific_status_code"], 0xBEEF);
    EXPECT_EQ(ns["id"], "1801552A");
    EXPECT_EQ(ns["iface"], "can0");
    EXPECT_DOUBLE_EQ(ns["t"].get<double>(), 1700000000.000250);

    const json& imu = r.lines[1];
    EXPECT_EQ(imu["type"], "uavcan.equipment.ahrs.RawIMU");
    EXPECT_EQ(imu["tid"], 5);
    EXPECT_EQ(imu["timestamp"]["usec"], 1000000);
    EXPECT_EQ(imu["integration_interval"], double(0.005f));
    EXPECT_EQ(imu["rate_gyro_latest"], json({0.0999755859375, -0.199951171875, 0.5}));
    EXPECT_EQ(imu["rate_gyro_integral"], json({double(0.0005f), double(-0.001f), double(0.0025f)}));
    EXPECT_EQ(imu["accelerometer_latest"], json({0.0, 0.0, -9.8046875}));
    EXPECT_EQ(imu["accelerometer_integral"], json({0.0, 0.0, double(-0.049f)}));
    EXPECT_EQ(imu["covariance"], json::array());

    const json& cmd = r.lines[2];
    EXPECT_EQ(cmd["type"], "uavcan.equipment.camera_gimbal.AngularCommand");
    EXPECT_EQ(cmd["tid"], 31);
    EXPECT_EQ(cmd["gimbal_id"], 0);
    EXPECT_EQ(cmd["mode"]["command_mode"], 2);
    EXPECT_EQ(cmd["quaternion_xyzw"], json({0.0, 0.0, 0.382568359375, 0.923828125}));
    EXPECT_NE(r.err.find("3 messages decoded"), std::string::npos) << r.err;
  }
}

TEST(CliCanDecode, StandardIdsFollowTheOptions) {
  const std::string log =
      "(1700000000.000100) can0 001#8A3C8880A3333865\n"       // MIT command, DM4310, misc.txt
      "(1700000000.000200) can0 011#1180008008001E20\n"       // Damiao reply, misc.txt
      "(1700000000.000300) can0 001#FFFFFFFFFFFFFFFC\n"       // enter motor mode
      "(1700000000.000400) can0 1FF#03E8FC1800000000\n"       // GM6020 voltage, misc.txt
      "(1700000000.000500) can0 206#1000FF9C012C2800\n"       // GM6020 feedback, motor 2
      "(1700000000.000600) can0 02E#0000003F00000000\n"       // ODrive Set_Input_Torque 0.5, misc.txt
      "(1700000000.000700) can0 027#0800000000000000\n"       // ODrive Set_Axis_State CLOSED_LOOP
      "(1700000000.000800) can0 029#R\n"                      // ODrive encoder request
      "(1700000000.000900) can0 021#0000000008000100 R\n";    // ODrive heartbeat (candump -x)
  CliRun r = decode(log, "--mit 1@0x11=dm4310-24v --gm6020 --odrive 1");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 9u) << r.out << r.err;
  EXPECT_EQ(r.lines[0]["type"], "mit.Command");
  EXPECT_EQ(r.lines[0]["motor"], 1);
  EXPECT_NEAR(r.lines[0]["p_des"].get<double>(), 1.0, 25.0 / 65535);
  EXPECT_NEAR(r.lines[0]["v_des"].get<double>(), 2.0, 60.0 / 4095);
  EXPECT_NEAR(r.lines[0]["kp"].get<double>(), 20.0, 500.0 / 4095);
  EXPECT_NEAR(r.lines[0]["kd"].get<double>(), 1.0, 5.0 / 4095);
  EXPECT_NEAR(r.lines[0]["t_ff"].get<double>(), 0.5, 20.0 / 4095);
  EXPECT_EQ(r.lines[1]["type"], "mit.damiao.Reply");
  EXPECT_EQ(r.lines[1]["error"], 1);
  EXPECT_NEAR(r.lines[1]["position"].get<double>(), 0.000191, 5e-7);
  EXPECT_EQ(r.lines[1]["t_mos"], 30);
  EXPECT_EQ(r.lines[1]["t_rotor"], 32);
  EXPECT_EQ(r.lines[2]["type"], "mit.EnterMotorMode");
  EXPECT_EQ(r.lines[3]["type"], "dji.gm6020.VoltageCommand");
  EXPECT_EQ(r.lines[3]["voltage"], json({1000, -1000, 0, 0}));
  EXPECT_EQ(r.lines[4]["type"], "dji.gm6020.Feedback");
  EXPECT_EQ(r.lines[4]["motor"], 2);
  EXPECT_EQ(r.lines[4]["angle"], 4096);
  EXPECT_EQ(r.lines[4]["speed_rpm"], -100);
  EXPECT_EQ(r.lines[4]["torque_current"], 300);
  EXPECT_EQ(r.lines[4]["temperature"], 40);
  EXPECT_EQ(r.lines[5]["type"], "odrive.Set_Input_Torque");
  EXPECT_EQ(r.lines[5]["Input_Torque"], 0.5);
  EXPECT_EQ(r.lines[6]["Axis_Requested_State"], 8);
  EXPECT_EQ(r.lines[7]["request"], true);
  EXPECT_EQ(r.lines[8]["type"], "odrive.Heartbeat");
  EXPECT_EQ(r.lines[8]["Axis_State"], 8);
  EXPECT_EQ(r.lines[8]["Trajectory_Done_Flag"], true);

  // Without the options, the same standard IDs are counted, not guessed.
  r = decode(log, "");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(r.lines.empty());
  EXPECT_NE(r.err.find("standard IDs without a protocol: 9 frames"), std::string::npos) << r.err;
}

TEST(CliCanDecode, HostileFramesAreCountedAndBadLinesNamed) {
  long long t = 1700000000000000;
  auto transfers = vectors::dronecan_transfers("dronecan_libcanard.txt");
  std::string log;
  auto imu = transfers[1].frames;
  imu[3].data[1] ^= 0x01;  // corrupt: bad CRC
  for (const auto& f : imu) log += candump(f, t += 100);
  log += candump(transfers[0].frames[0], t += 100);
  log += candump(transfers[0].frames[0], t += 100);  // the same transfer again: stale
  log += "(1700000000.900000) can0 011#11800080\n";  // Damiao reply, 4 bytes
  log += "this is not a frame\n";
  log += "(1700000000.900001) can0 12#00\n";
  log += "(1700000000.900002) can0 123#ABC\n";
  log += "(1700000000.900003) can0 123##1" + std::string(18, 'A') + "\n";  // FD length 9
  log += "\n";
  const CliRun r = decode(log, "--mit 1@0x11=dm4310-24v");
  EXPECT_EQ(r.status, 1);
  ASSERT_EQ(r.lines.size(), 1u) << r.out;
  EXPECT_EQ(r.lines[0]["type"], "uavcan.protocol.NodeStatus");
  EXPECT_NE(r.err.find("bus.log:11: expected"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bus.log:12: CAN ID '12' is not 3 (standard) or 8 (extended) hex digits"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("bus.log:13: data 'ABC' has an odd number of hex digits"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bus.log:14: 9 data bytes is not a CAN FD length"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("15 lines, 10 frames, 1 messages decoded, 4 bad lines"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("dronecan rejected 2: bad_crc 1 stale_transfer_id 1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mit rejected 1: wrong_length 1"), std::string::npos) << r.err;
}

TEST(CliCanDecode, CanFdRawImuAndInterfacesApart) {
  // RawIMU in one CAN FD frame (no TAO: a 6-bit covariance length, here 0, then padding).
  std::string imu_fd = "(1700000000.000100) can1 1003EB2A##0";
  const auto payload = vectors::dronecan_transfers("dronecan_libcanard.txt")[1].payload;
  std::ostringstream hex;
  hex << std::uppercase << std::hex << std::setfill('0');
  for (const auto b : payload) hex << std::setw(2) << int(b);
  hex << "00";  // the 6-bit length prefix 0 and 2 bits of padding
  for (int i = 0; i < 15; ++i) hex << "00";
  hex << "C7";  // start, end, toggle 0, transfer ID 7
  imu_fd += hex.str() + "\n";
  const CliRun r = decode(imu_fd, "");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 1u) << r.err;
  EXPECT_EQ(r.lines[0]["type"], "uavcan.equipment.ahrs.RawIMU");
  EXPECT_EQ(r.lines[0]["iface"], "can1");
  EXPECT_EQ(r.lines[0]["tid"], 7);
  EXPECT_EQ(r.lines[0]["accelerometer_latest"], json({0.0, 0.0, -9.8046875}));
  EXPECT_EQ(r.lines[0]["covariance"], json::array());
}

TEST(CliCanDecode, InvalidUtf8InAnInterfaceNameIsReplacedNotFatal) {
  // The log's bytes go into "iface": 0xFF is not UTF-8; the line still prints, as U+FFFD.
  std::string log;
  int tid = 0;  // the tail byte's transfer ID: 0, 1, 2 (a repeated one on can0 would be stale)
  for (const char* iface : {"can0", "can\xFF" "0", "can0"})
    log += std::string("(1700000000.000100) ") + iface + " 1801552A#D204000050EFBEC" + std::to_string(tid++) + "\n";
  const CliRun r = decode(log, "");  // every output line parses as JSON (decode() throws otherwise)
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 3u) << r.out << r.err;
  EXPECT_EQ(r.lines[0]["iface"], "can0");
  EXPECT_EQ(r.lines[1]["iface"], "can\xEF\xBF\xBD" "0");
  EXPECT_EQ(r.lines[2]["iface"], "can0");
  for (const json& l : r.lines) EXPECT_EQ(l["type"], "uavcan.protocol.NodeStatus");
  EXPECT_NE(r.err.find("3 lines, 3 frames, 3 messages decoded"), std::string::npos) << r.err;
}

TEST(CliCanDecode, MitRangesWhoseDecodedValuesOverflowAreRefused) {
  const CliRun r = decode("(1700000000.000100) can0 011#1180008008001E20\n", "--mit '1@0x11=damiao:1e308,1e308,1e308,1e308,1e308'");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(r.lines.empty()) << r.out;
  EXPECT_NE(r.err.find("--mit '1@0x11=damiao:1e308,1e308,1e308,1e308,1e308': range '1e308' is too large"), std::string::npos)
      << r.err;
  EXPECT_EQ(decode("", "--mit 1@0x11=damiao:12.5,30,1e301").status, 2);
  const CliRun big = decode("(1700000000.000100) can0 011#1180008008001E20\n", "--mit 1@0x11=damiao:1e300,1e300,1e300");
  ASSERT_EQ(big.status, 0) << big.err;
  ASSERT_EQ(big.lines.size(), 1u) << big.err;
  EXPECT_TRUE(big.lines[0]["position"].is_number()) << big.out;
  EXPECT_TRUE(big.lines[0]["torque"].is_number()) << big.out;
}

TEST(CliCanDecode, AFailedWriteToStdoutIsReportedWithStatus2) {
  const fs::path log = fs::temp_directory_path() / ("gimbal_can_full_" + std::to_string(::getpid()) + ".log");
  const fs::path err = fs::path(log).replace_extension(".err");
  std::ofstream(log) << "(1700000000.000100) can0 1801552A#D204000050EFBEC0\n";
  const std::string cmd =
      std::string(GIMBAL_CLI_EXE) + " can decode " + log.string() + " > /dev/full 2> " + err.string();
  const int raw = std::system(cmd.c_str());
  const std::string text = slurp(err);
  fs::remove(log);
  fs::remove(err);
  ASSERT_TRUE(WIFEXITED(raw));
  EXPECT_EQ(WEXITSTATUS(raw), 2) << text;
  EXPECT_NE(text.find("gimbal can decode: cannot write the output: No space left on device"), std::string::npos) << text;
}

TEST(CliCanDecode, BadOptionsAndMissingFileExitWith2) {
  EXPECT_EQ(decode("", "--mit 1=nope").status, 2);
  EXPECT_NE(decode("", "--mit 1=nope").err.find("--mit '1=nope': unknown model 'nope'"), std::string::npos);
  EXPECT_EQ(decode("", "--mit 1@1=dm4310-24v").status, 2);  // command ID = reply ID
  EXPECT_EQ(decode("", "--mit 0x801=dm4310-24v").status, 2);
  EXPECT_EQ(decode("", "--odrive 64").status, 2);
  EXPECT_EQ(decode("", "--mit 1=katz:12.5,65,18").status, 0);
  const int raw = std::system((std::string(GIMBAL_CLI_EXE) + " can decode /nonexistent.log 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(raw), 2);
}

}  // namespace
