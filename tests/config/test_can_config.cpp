// gimbal.toml (firmware/host/can_config): every validation rule provoked and named by its key
// path, the bus-load arithmetic against hand computations, the shipped configurations, and
// `gimbal can check` run as a binary (exit codes, text and JSON).
#include "host/can_config.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using gimbal::host::CanCheck;
using gimbal::host::check_can_config;

const fs::path kSource = GIMBAL_SOURCE_DIR;
const fs::path kConfigs = kSource / "firmware/targets/linux/configs";
const char* const kShipped[] = {"gm6020_3axis.toml", "dm4310_3axis_dronecan_imu.toml", "odrive_3axis.toml",
                                "fd_dm4310_3axis.toml"};

// ---- building files --------------------------------------------------------------------------

/// lines + extra, without the lines whose key extra sets again (TOML forbids a repeated key).
std::string table(const std::vector<std::string>& lines, const std::string& extra) {
  std::string out;
  for (const std::string& l : lines) {
    const std::string key = l.substr(0, l.find(' '));
    if (extra.rfind(key + " ", 0) == 0 || extra.find("\n" + key + " ") != std::string::npos) continue;
    out += l + "\n";
  }
  return out + extra + "\n";
}
std::string bus(const std::string& extra = "") { return table({"[bus]", "bitrate = 1000000"}, extra); }
std::string mit(int id, int master, const std::string& extra = "") {
  return table({"[[joint]]", "name = \"j" + std::to_string(id) + "_" + std::to_string(master) + "\"", "driver = \"mit\"",
                "id = " + std::to_string(id), "master_id = " + std::to_string(master), "motor = \"dm4310_24v\"",
                "direction = 1", "max_torque = 2"},
               extra);
}
std::string gm(int id, const std::string& extra = "") {
  return table({"[[joint]]", "name = \"g" + std::to_string(id) + "\"", "driver = \"gm6020\"", "id = " + std::to_string(id),
                "direction = 1", "max_torque = 1"},
               extra);
}
std::string od(int node, const std::string& extra = "") {
  return table({"[[joint]]", "name = \"o" + std::to_string(node) + "\"", "driver = \"odrive\"", "node = " + std::to_string(node),
                "torque_constant = 0.1", "direction = 1", "max_torque = 1"},
               extra);
}
std::string imu(const std::string& extra = "") { return "[imu]\nnode_id = 10\nrate_hz = 100\n" + extra + "\n"; }
/// A valid 3-joint file at 100 Hz (MIT 1..3 replying on 0x11..0x13, IMU node 10 at 100 Hz).
std::string valid() { return "control_rate_hz = 100\n" + bus() + mit(1, 0x11) + mit(2, 0x12) + mit(3, 0x13) + imu(); }

CanCheck check(const std::string& text) { return check_can_config(text, "t.toml"); }

std::string all(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& l : v) s += l + "\n";
  return s;
}

bool has(const std::vector<std::string>& v, const std::string& needle) {
  for (const auto& l : v)
    if (l.find(needle) != std::string::npos) return true;
  return false;
}

// ---- valid files -----------------------------------------------------------------------------

TEST(CanConfig, ValidFileHasNoErrorsOrWarnings) {
  const CanCheck r = check(valid());
  EXPECT_TRUE(r.parsed);
  EXPECT_TRUE(r.errors.empty()) << all(r.errors);
  EXPECT_TRUE(r.config.warnings.empty()) << all(r.config.warnings);
  ASSERT_EQ(r.config.joints.size(), 3u);
  EXPECT_EQ(r.config.joints[1].mit_id, 2);
  EXPECT_EQ(r.config.joints[1].mit_master_id, 0x12);
  EXPECT_EQ(r.config.joints[1].mit_variant, gimbal::protocols::mit::Variant::damiao);
  EXPECT_DOUBLE_EQ(r.config.joints[1].mit_limits.t_max, 10);
}

TEST(CanConfig, ShippedConfigurationsLoadWithoutErrorsOrWarnings) {
  for (const char* name : kShipped) {
    const CanCheck r = gimbal::host::check_can_config_file((kConfigs / name).string());
    EXPECT_TRUE(r.errors.empty()) << name << "\n" << all(r.errors);
    EXPECT_TRUE(r.config.warnings.empty()) << name << "\n" << all(r.config.warnings);
    EXPECT_EQ(r.config.joints.size(), 3u) << name;
    EXPECT_LT(r.load.fraction, gimbal::host::kLoadWarning) << name;
    EXPECT_FALSE(r.config.model.empty()) << name;
    const auto sys = gimbal::host::load_system_config<float, 3>((kConfigs / name).string());
    EXPECT_EQ(sys.joints[0].type, r.config.joints[0].type);
  }
}

TEST(CanConfig, ConvertsUnitsAndScalar) {
  const auto c = gimbal::host::parse_can_config(
      "control_rate_hz = 500\n" + bus() + mit(1, 0x11, "zero_offset_deg = 90\ntimeout_ms = 12.5\ngear_ratio = 2") +
          mit(2, 0x12, "direction = -1") + mit(3, 0x13) + imu("mount_rpy_deg = [0, 0, 90]"),
      "t.toml");
  EXPECT_NEAR(c.joints[0].zero_offset, std::acos(-1.0) / 2, 1e-15);
  EXPECT_EQ(c.joints[0].timeout_ns, 12'500'000);
  EXPECT_EQ(c.joints[0].gear_ratio, 2);
  const auto f = gimbal::host::to_system_config<float, 3>(c);
  EXPECT_EQ(f.joints[1].direction, -1.0f);
  EXPECT_NEAR(f.joints[0].zero_offset, 1.5707963f, 1e-6f);
  // yaw 90 deg: the IMU's x axis is {t}'s y axis.
  const double expect[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(c.imu.rotation[std::size_t(k)], expect[k], 1e-15) << k;
  EXPECT_THROW((gimbal::host::to_system_config<double, 2>(c)), gimbal::host::CanConfigError);
  // The commands' axes: DroneCAN's frd unless told.
  EXPECT_EQ(c.commands.frame, gimbal::hal::can::CommandFrame::frd);
  const auto flu = gimbal::host::parse_can_config(bus() + mit(1, 0x11) + mit(2, 0x12) + mit(3, 0x13) +
                                                      "[commands]\nframe = \"flu\"\n",
                                                  "t.toml");
  EXPECT_EQ(flu.commands.frame, gimbal::hal::can::CommandFrame::flu);
  EXPECT_EQ((gimbal::host::to_system_config<float, 3>(flu).commands.frame), gimbal::hal::can::CommandFrame::flu);
}

TEST(CanConfig, NoImuTableMeansNoImuOnTheBus) {
  const CanCheck r = check(bus() + gm(1));
  EXPECT_TRUE(r.errors.empty()) << all(r.errors);
  EXPECT_FALSE(r.config.imu.enabled);
  for (const auto& it : r.load.items) EXPECT_EQ(it.device.find("imu"), std::string::npos);
}

// ---- every rule, with the key path in the message ---------------------------------------------

struct Case {
  std::string text;
  std::string expect;  // substring of one error
};

TEST(CanConfig, EveryRuleNamesItsKey) {
  const std::string j3 = mit(1, 0x11) + mit(2, 0x12) + mit(3, 0x13);
  const std::vector<Case> cases = {
      // structure, types, unknown keys
      {j3 + imu(), "bus: is required"},
      {"bus = 1\n" + j3, "bus: must be a table"},
      {bus(), "joint: is required"},
      {"joint = 5\n" + bus(), "joint: must be an array of tables"},
      {"contorl_rate_hz = 500\n" + bus() + j3, "contorl_rate_hz: unknown key"},
      {bus("bitrat = 1000000") + j3, "bus.bitrat: unknown key"},
      {bus() + mit(1, 0x11) + mit(2, 0x12, "nodee = 3") + mit(3, 0x13), "joint[1].nodee: unknown key"},
      {bus() + mit(1, 0x11, "node = 3"), "joint[0].node: unknown key"},  // an odrive key on a mit joint
      {bus() + j3 + imu("rate = 5"), "imu.rate: unknown key"},
      {bus() + j3 + "[commands]\nenable = true\n", "commands.enable: unknown key"},
      {"[bus]\nbitrate = \"1M\"\n" + j3, "bus.bitrate: must be an integer"},
      {"[bus]\n" + j3, "bus.bitrate: is required"},
      {bus("interface = \"a_very_long_interface_name\"") + j3, "bus.interface: must be 1 to 15 characters"},
      {bus("interface = \"ca n0\"") + j3, "bus.interface: must not contain '/', ':', white space"},
      {bus("interface = \"can/0\"") + j3, "bus.interface: must not contain '/', ':', white space"},
      {bus("interface = \"..\"") + j3, "bus.interface: '..' is not an interface name"},
      {"control_rate_hz = 10\n" + bus() + j3, "control_rate_hz: must be in [50, 100000]"},
      // bus
      {"[bus]\nbitrate = 900000\n" + j3, "bus.bitrate: must be a standard CAN bit rate"},
      {bus("fd = true") + j3, "bus.data_bitrate: is required with fd = true"},
      {"[bus]\nbitrate = 1000000\nfd = true\ndata_bitrate = 500000\n" + j3, "bus.data_bitrate: must be at least bitrate"},
      {"[bus]\nbitrate = 1000000\nfd = true\ndata_bitrate = 3000000\n" + j3, "bus.data_bitrate: must be a usual CAN FD"},
      {bus("data_bitrate = 2000000") + j3, "bus.data_bitrate: needs fd = true"},
      {bus("node_id = 0") + j3, "bus.node_id: must be in [1, 127]"},
      {bus("node_id = 128") + j3, "bus.node_id: must be in [1, 127]"},
      {bus("fd_devices_ok = true") + j3, "bus.fd_devices_ok: only means something with fd = true"},
      // joints: required fields, ranges
      {bus() + "[[joint]]\nname = \"a\"\ndirection = 1\nmax_torque = 1\n", "joint[0].driver: is required"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"can\"\ndirection = 1\nmax_torque = 1\n", "joint[0].driver: must be one of"},
      {bus() + "[[joint]]\ndriver = \"gm6020\"\nid = 1\ndirection = 1\nmax_torque = 1\n", "joint[0].name: is required"},
      {bus() + mit(1, 0x11) + mit(2, 0x12) + mit(0x800, 0x13), "joint[2].id: must be in [0, 2047]"},
      {bus() + mit(1, 0x800), "joint[0].master_id: must be in [0, 2047]"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"mit\"\ndirection = 1\nmax_torque = 1\nmotor = \"dm4310_24v\"\n",
       "joint[0].id: is required for driver mit"},
      {bus() + gm(8), "joint[0].id: must be in [1, 7]"},
      {bus() + gm(0), "joint[0].id: must be in [1, 7]"},
      {bus() + od(64), "joint[0].node: must be in [0, 63]"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"odrive\"\nnode = 1\ndirection = 1\nmax_torque = 1\n",
       "joint[0].torque_constant: is required for driver odrive"},
      {bus() + mit(1, 0x11) + mit(2, 0x12, "direction = 0.5"), "joint[1].direction: must be +1 or -1"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"gm6020\"\nid = 1\nmax_torque = 1\n", "joint[0].direction: is required"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"gm6020\"\nid = 1\ndirection = 2\nmax_torque = 1\n",
       "joint[0].direction: must be +1 or -1"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"gm6020\"\nid = 1\ndirection = 1\nmax_torque = -1\n",
       "joint[0].max_torque: must be in (0, 1000]"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"gm6020\"\nid = 1\ndirection = 1\n", "joint[0].max_torque: is required"},
      {bus() + mit(1, 0x11, "gear_ratio = -2"), "joint[0].gear_ratio: must be in (0, 1000]"},
      {bus() + mit(1, 0x11, "timeout_ms = -1"), "joint[0].timeout_ms: must be in (0, 10000]"},
      {bus() + mit(1, 0x11, "zero_offset_deg = 400"), "joint[0].zero_offset_deg: must be in [-360, 360]"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"mit\"\nid = 1\ndirection = 1\nmax_torque = 12\nmotor = \"dm4310_24v\"\n",
       "joint[0].max_torque: 12 N m at the joint is 12 N m at the motor"},
      {bus() + gm(1, "mode = \"current\"\nmax_torque = 3"), "joint[0].max_torque"},  // current range 2.22 N m
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"mit\"\nid = 1\ndirection = 1\nmax_torque = 1\n",
       "joint[0].motor: is required for driver mit"},
      {bus() + mit(1, 0x11, "p_max = 12.5"), "joint[0].motor: give either motor or the explicit ranges"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"mit\"\nid = 1\ndirection = 1\nmax_torque = 1\np_max = 12.5\nv_max = 30\n"
                 "variant = \"cubemars\"\n",
       "joint[0].t_max: is required for driver mit"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"mit\"\nid = 1\ndirection = 1\nmax_torque = 1\np_max = -1\nv_max = 30\n"
                 "t_max = 5\nvariant = \"cubemars\"\n",
       "joint[0].p_max: must be in (0, 10000]"},
      {bus() + "[[joint]]\nname = \"a\"\ndriver = \"mit\"\nid = 1\ndirection = 1\nmax_torque = 1\np_max = 1\nv_max = 30\n"
                 "t_max = 5\n",
       "joint[0].variant: is required for driver mit"},
      {bus() + mit(1, 0x11, "motor = \"dm9999\""), "joint[0].motor: must be one of dm4310_24v"},
      {bus() + mit(1, 0x11) + mit(2, 0x12, "name = \"j1_17\""), "joint[1].name: \"j1_17\" is also the name of joint[0]"},
      {bus() + mit(1, 0x11) + mit(2, 0x12) + mit(3, 0x13) + mit(4, 0x14) + mit(5, 0x15) + mit(6, 0x16) +
           mit(7, 0x17) + mit(8, 0x18),
       "joint: at most 7 joints"},
      // ID collisions
      {bus() + mit(1, 0x11) + mit(1, 0x12), "joint[1].id: ID 0x001: the MIT command ID of joint[1]"},
      {bus() + mit(1, 0x11) + mit(2, 0x01), "joint[1].master_id: ID 0x001: the MIT reply ID of joint[1]"},
      {bus() + mit(1, 0x01), "joint[0].master_id: ID 0x001"},  // its own command ID
      {bus() + mit(0x01, 0x20) + mit(0x11, 0x20), "joint[1].master_id: reply ID 0x020 is shared with joint[0] and their replies carry the same motor ID 1"},
      {bus() + mit(1, 0x20) + mit(2, 0x20, "variant = \"cubemars\""), "joint[1].master_id: reply ID 0x020 is shared with joint[0], which replies in another format"},
      {bus() + od(1) + od(1), "joint[1].node: ID 0x020: the ODrive node 1"},
      {bus() + od(1) + mit(0x25, 0x11), "joint[1].id: ID 0x025: the MIT command ID of joint[1]"},
      {bus() + mit(0x25, 0x11) + od(1), "joint[1].node: ID 0x025"},
      {bus() + gm(1) + gm(1), "joint[1].id: ID 0x205: the GM6020 feedback ID of joint[1]"},
      {bus() + gm(1) + "[[other_device]]\nname = \"shooter\"\ntype = \"c620\"\nids = [5]\n",
       "other_device[0].ids[0]: ID 0x205: the c620 feedback ID of ESC 5"},
      {bus() + gm(1) + "[[other_device]]\nname = \"shooter\"\ntype = \"c610\"\nids = [6]\n",
       "other_device[0].ids[0]: ID 0x1FF: the c610 group command ID"},
      {bus() + gm(1) + "[[other_device]]\nname = \"x\"\ntype = \"raw\"\nids = [0x1FF]\n", "other_device[0].ids[0]: ID 0x1FF"},
      {bus() + gm(5) + "[[other_device]]\nname = \"x\"\ntype = \"raw\"\nids = [0x2FF]\n", "other_device[0].ids[0]: ID 0x2FF"},
      {bus() + gm(1, "mode = \"current\"") + mit(0x1FE, 0x11), "joint[1].id: ID 0x1FE"},
      {bus() + gm(6, "mode = \"current\"") + mit(0x2FE, 0x11), "joint[1].id: ID 0x2FE"},
      {bus() + od(15) + gm(1), "ID 0x1FF"},  // ODrive node 15 = 0x1E0..0x1FF
      {bus() + mit(1, 0x11) + "[[other_device]]\nname = \"x\"\ntype = \"raw\"\nids = [0x11]\n", "other_device[0].ids[0]: ID 0x011"},
      {bus() + mit(1, 0x11) + "[[other_device]]\nname = \"x\"\ntype = \"raw\"\nids = [0x800]\n", "other_device[0].ids[0]: must be in [0, 2047]"},
      {bus() + mit(1, 0x11) + "[[other_device]]\nname = \"x\"\ntype = \"c620\"\nids = [9]\n", "other_device[0].ids[0]: must be in [1, 8]"},
      {bus() + mit(1, 0x11) + "[[other_device]]\nname = \"x\"\ntype = \"can\"\nids = [9]\n", "other_device[0].type: must be one of"},
      {bus() + mit(1, 0x11) + "[[other_device]]\nname = \"x\"\ntype = \"raw\"\n", "other_device[0].ids: is required"},
      {bus() + mit(1, 0x11) + "[[other_device]]\nname = \"x\"\ntype = \"raw\"\ndlc = 12\nids = [5]\n", "other_device[0].dlc: at most 8 bytes"},
      // DroneCAN node IDs
      {bus("node_id = 10") + j3 + imu(), "imu.node_id: DroneCAN node ID 10 of the IMU is also bus.node_id"},
      {bus() + j3 + imu() + "[commands]\nenabled = true\nsources = [10]\n", "commands.sources[0]: DroneCAN node ID 10"},
      {bus() + j3 + imu() + "[commands]\nenabled = true\nsources = [1, 1]\n", "commands.sources[1]: DroneCAN node ID 1"},
      {bus() + j3 + imu() + "[[other_device]]\nname = \"gps\"\ntype = \"dronecan\"\nids = [20]\n",
       "other_device[0].ids[0]: DroneCAN node ID 20"},
      {bus() + j3 + "[imu]\nnode_id = 0\n", "imu.node_id: must be in [1, 127]"},
      {bus() + j3 + "[imu]\nnode_id = 128\n", "imu.node_id: must be in [1, 127]"},
      {bus() + j3 + "[imu]\nrate_hz = 100\n", "imu.node_id: is required"},
      // IMU mount
      {bus() + j3 + imu("rotation = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]"), "imu.rotation: has determinant -1"},
      {bus() + j3 + imu("rotation = [[1, 0, 0], [0, 1, 0], [0, 0.5, 1]]"), "imu.rotation: is not a rotation"},
      {bus() + j3 + imu("rotation = [[1, 0, 0], [0, 1, 0]]"), "imu.rotation: must be 3 rows of 3"},
      {bus() + j3 + imu("rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nmount_rpy_deg = [0, 0, 0]"), "imu.mount_rpy_deg: give either"},
      {bus() + j3 + imu("mount_rpy_deg = [0, 0]"), "imu.mount_rpy_deg: must be an array of 3 numbers"},
      {bus() + j3 + imu("fd = true"), "imu.fd: needs bus.fd = true"},
      {bus() + j3 + imu("covariance_len = 37"), "imu.covariance_len: must be in [0, 36]"},
      // timeouts against the feedback period
      {"control_rate_hz = 500\n" + bus() + mit(1, 0x11, "timeout_ms = 1"), "joint[0].timeout_ms: 1 ms is shorter than the period"},
      {bus() + gm(1, "timeout_ms = 0.5"), "joint[0].timeout_ms: 0.5 ms is shorter than the period"},
      {bus() + od(1, "encoder_rate_hz = 100\ntimeout_ms = 5"), "joint[0].timeout_ms: 5 ms is shorter than the period"},
      {bus() + j3 + imu("timeout_ms = 5"), "imu.timeout_ms: 5 ms is shorter than the period"},
      // commands
      {bus() + j3 + "[commands]\nenabled = true\n", "commands.sources: is required with enabled = true"},
      {bus() + j3 + "[commands]\nenabled = true\nsources = [1,2,3,4,5,6,7,8,9]\n", "commands.sources: at most 8"},
      {bus() + j3 + "[commands]\nenabled = true\nsources = [0]\n", "commands.sources[0]: must be in [1, 127]"},
      {bus() + j3 + "[commands]\ngimbal_id = 256\n", "commands.gimbal_id: must be in [0, 255]"},
      {bus() + j3 + "[commands]\nmax_rate_hz = 0\n", "commands.max_rate_hz: must be in (0, 1000]"},
      {bus() + j3 + "[commands]\nrate_timeout_ms = 0\n", "commands.rate_timeout_ms: must be in [1, 10000]"},
      {bus() + j3 + "[commands]\nframe = \"ned\"\n", "commands.frame: must be one of"},
      // bus load above 100 %: 3 MIT motors at 2 kHz
      {"control_rate_hz = 2000\n" + bus() + j3, "bus load: 162 % of 1000000 bit/s with worst-case bit stuffing: above 100 %"},
      // model
      {"model = \"missing.urdf\"\n" + bus() + j3, "model: file not found"},
      {"model = \"" + (kSource / "tests/cli/pendulum.urdf").string() + "\"\n" + bus() + j3, "has 1 moving joints, the file 3"},
  };
  for (const Case& c : cases) {
    const CanCheck r = check(c.text);
    EXPECT_TRUE(has(r.errors, c.expect)) << "expected an error containing: " << c.expect << "\ngot:\n"
                                         << all(r.errors) << "file:\n"
                                         << c.text;
  }
}

TEST(CanConfig, WarningsNameTheirKey) {
  const std::string j3 = mit(1, 0x11) + mit(2, 0x12) + mit(3, 0x13);
  const std::vector<Case> cases = {
      {"control_rate_hz = 1000\n" + bus() + j3, "bus load: 81 % of 1000000 bit/s"},  // 6 x 135 bits per ms (Status only with commands on)
      {"control_rate_hz = 500\n" + bus() + mit(1, 0x11, "timeout_ms = 3"), "joint[0].timeout_ms: 3 ms is less than two periods"},
      {bus() + mit(1, 0x11, "variant = \"cubemars\""), "joint[0].variant: \"cubemars\" replies, but motor dm4310_24v is a damiao motor"},
      {"[bus]\nbitrate = 1000000\nfd = true\ndata_bitrate = 5000000\n" + mit(1, 0x11), "joint[0].driver: mit drives are classic CAN devices"},
      {"control_rate_hz = 500\n" + bus() + od(1, "encoder_rate_hz = 250"), "joint[0].encoder_rate_hz: 250 Hz is below control_rate_hz"},
      {"control_rate_hz = 500\n" + bus() + mit(1, 0x11) + "[imu]\nnode_id = 10\nrate_hz = 200\n",
       "imu.rate_hz: 200 Hz is below control_rate_hz (500)"},
  };
  for (const Case& c : cases) {
    const CanCheck r = check(c.text);
    EXPECT_TRUE(r.errors.empty()) << all(r.errors);
    EXPECT_TRUE(has(r.config.warnings, c.expect)) << "expected a warning containing: " << c.expect << "\ngot:\n"
                                                  << all(r.config.warnings);
  }
}

TEST(CanConfig, AllowedSharingIsNotACollision) {
  // Same reply ID, same variant, different motor IDs; GM6020s of one group; C620s of one group.
  const CanCheck r = check("control_rate_hz = 500\n" + bus() + mit(1, 0x20) + mit(2, 0x20) + gm(1) + gm(2) +
                           "[[other_device]]\nname = \"esc\"\ntype = \"c620\"\nids = [1, 2]\nrate_hz = 0\ncommand_rate_hz = 0\n");
  EXPECT_TRUE(r.errors.empty()) << all(r.errors);
  // A gear ratio brings the motor torque within range.
  EXPECT_TRUE(check(bus() + mit(1, 0x11, "max_torque = 12\ngear_ratio = 2")).errors.empty());
}

TEST(CanConfig, CollectsEveryErrorWithItsLine) {
  const std::string text =
      "[bus]\n"              // 1
      "bitrate = 900000\n"   // 2
      "node_id = 0\n"        // 3
      "\n"                   // 4
      "[[joint]]\n"          // 5
      "name = \"a\"\n"       // 6
      "driver = \"gm6020\"\n"// 7
      "id = 9\n"             // 8
      "direction = 0\n"      // 9
      "max_torque = 1\n"     // 10
      "typo = 1\n";          // 11
  const CanCheck r = check(text);
  EXPECT_TRUE(has(r.errors, "t.toml:2: bus.bitrate:")) << all(r.errors);
  EXPECT_TRUE(has(r.errors, "t.toml:3: bus.node_id:")) << all(r.errors);
  EXPECT_TRUE(has(r.errors, "t.toml:8: joint[0].id:")) << all(r.errors);
  EXPECT_TRUE(has(r.errors, "t.toml:9: joint[0].direction:")) << all(r.errors);
  EXPECT_TRUE(has(r.errors, "t.toml:11: joint[0].typo: unknown key")) << all(r.errors);
  EXPECT_THROW(gimbal::host::parse_can_config(text, "t.toml"), gimbal::host::CanConfigError);
  try {
    gimbal::host::parse_can_config(text, "t.toml");
  } catch (const gimbal::host::CanConfigError& e) {
    EXPECT_GE(e.errors().size(), 5u);
    EXPECT_NE(std::string(e.what()).find("bus.node_id"), std::string::npos);
  }
}

TEST(CanConfig, RejectedIdsMakeNoCollisions) {
  // joint[0].id = 9 is reported once; its default (1) must not collide with joint[1].id = 1.
  const CanCheck r = check(bus() + gm(9) + gm(1));
  ASSERT_EQ(r.errors.size(), 1u) << all(r.errors);
  EXPECT_TRUE(has(r.errors, "joint[0].id: must be in [1, 7]"));
}

TEST(CanConfig, SyntaxErrorGivesTheLine) {
  const CanCheck r = check("[bus]\nbitrate = 1000000\n\n[[joint]\nname = 1\n");
  EXPECT_FALSE(r.parsed);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].rfind("t.toml:4: TOML syntax:", 0), 0u) << r.errors[0];
}

TEST(CanConfig, MissingFileIsAClearError) {
  const CanCheck r = gimbal::host::check_can_config_file("/nonexistent/gimbal.toml");
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0], "/nonexistent/gimbal.toml: cannot open the configuration file");
  EXPECT_THROW(gimbal::host::load_can_config("/nonexistent/gimbal.toml"), gimbal::host::CanConfigError);
}

TEST(CanConfig, DirectoryIsAClearError) {
  const CanCheck r = gimbal::host::check_can_config_file("/tmp");
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0], "/tmp: is a directory, not a configuration file");
}

// Both IMU mounting forms: one error for the pair, not also "unknown key" for the second.
TEST(CanConfig, RotationAndMountAnglesTogetherIsOneError) {
  const CanCheck r = check("control_rate_hz = 100\n" + bus() + mit(1, 0x11) + mit(2, 0x12) + mit(3, 0x13) +
                           imu("rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\nmount_rpy_deg = [0, 0, 90]"));
  ASSERT_EQ(r.errors.size(), 1u) << all(r.errors);
  EXPECT_TRUE(has(r.errors, "imu.mount_rpy_deg: give either rotation or mount_rpy_deg, not both")) << all(r.errors);
}

TEST(CanConfig, NeverThrowsOnMangledInput) {
  std::string base;
  {
    std::ifstream in(kConfigs / "dm4310_3axis_dronecan_imu.toml");
    std::ostringstream s;
    s << in.rdbuf();
    base = s.str();
  }
  ASSERT_FALSE(base.empty());
  std::mt19937 rng(7);
  const std::string alphabet = "[]=\"0123456789.-+xe_ \n#aqz{},";
  for (int trial = 0; trial < 400; ++trial) {
    std::string t = base;
    const int edits = 1 + int(rng() % 6);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % t.size();
      switch (rng() % 3) {
        case 0: t.erase(pos, 1 + rng() % 12); break;
        case 1: t.insert(pos, 1, alphabet[rng() % alphabet.size()]); break;
        default: t[pos] = alphabet[rng() % alphabet.size()]; break;
      }
      if (t.empty()) t = "x";
    }
    EXPECT_NO_THROW({
      const CanCheck r = check(t);
      (void)r;
    }) << t;
  }
}

// ---- bus load against hand computations -------------------------------------------------------

// Independent count of a classic frame's bits (ISO 11898-1 field by field) and of its worst-case
// stuff bits (Davis et al. 2007: one stuff bit per 4 bits after the first 5 of the stuffed part).
int hand_classic_bits(bool extended, int n) {
  const int sof = 1, crc = 15, dlc = 4;
  const int arbitration = extended ? 11 + 1 /*SRR*/ + 1 /*IDE*/ + 18 + 1 /*RTR*/ : 11 + 1 /*RTR*/;
  const int control = extended ? 2 /*r1 r0*/ + dlc : 1 /*IDE*/ + 1 /*r0*/ + dlc;
  const int stuffed = sof + arbitration + control + 8 * n + crc;  // 34 + 8n or 54 + 8n
  const int tail = 1 /*CRC delimiter*/ + 2 /*ACK*/ + 7 /*EOF*/ + 3 /*IFS*/;
  return stuffed + (stuffed - 1) / 4 + tail;
}

TEST(BusLoad, ClassicFrameBitsMatchTheWorstCaseFormula) {
  EXPECT_EQ(gimbal::host::classic_frame_bits(false, 8), 135);  // 55 + 10 n (Davis et al.)
  EXPECT_EQ(gimbal::host::classic_frame_bits(true, 8), 160);   // 80 + 10 n
  EXPECT_EQ(gimbal::host::classic_frame_bits(false, 0), 55);
  for (int n = 0; n <= 8; ++n) {
    EXPECT_EQ(gimbal::host::classic_frame_bits(false, std::size_t(n)), hand_classic_bits(false, n)) << n;
    EXPECT_EQ(gimbal::host::classic_frame_bits(true, std::size_t(n)), hand_classic_bits(true, n)) << n;
    EXPECT_EQ(gimbal::host::classic_frame_bits(false, std::size_t(n)), 55 + 10 * n) << n;
    EXPECT_EQ(gimbal::host::classic_frame_bits(true, std::size_t(n)), 80 + 10 * n) << n;
  }
  EXPECT_DOUBLE_EQ(gimbal::host::frame_time_s(false, false, 8, 500'000, 0), 135 / 500e3);
}

TEST(BusLoad, FdFrameTimeByHand) {
  // Standard ID, 64 bytes, 1 / 5 Mbit/s. Nominal: 17 arbitration bits (SOF, 11 ID, RRS, IDE,
  // FDF, res, BRS) + 4 stuff bits + 13 (CRC delimiter, ACK, ACK delimiter, EOF, IFS) = 34.
  // Data: ESI + DLC + 512 = 517, stuff floor((17 + 517 - 1) / 4) - 4 = 129, stuff count 4 +
  // CRC-21 + 7 fixed stuff bits = 32: 678 bits at 5 Mbit/s.
  EXPECT_NEAR(gimbal::host::frame_time_s(false, true, 64, 1'000'000, 5'000'000), 34e-6 + 678 / 5e6, 1e-15);
  // Extended ID, 12 bytes (CRC-17): nominal 36 + 8 + 13 = 57; data 5 + 96 = 101, stuff
  // floor((36 + 101 - 1) / 4) - 8 = 26, 4 + 17 + 6 = 27: 154 bits at 2 Mbit/s.
  EXPECT_NEAR(gimbal::host::frame_time_s(true, true, 12, 1'000'000, 2'000'000), 57e-6 + 154 / 2e6, 1e-15);
}

TEST(BusLoad, OneMitMotorByHand) {
  const CanCheck r = check("control_rate_hz = 1000\n" + bus("status_rate_hz = 0") + mit(1, 0x11));
  ASSERT_TRUE(r.errors.empty()) << all(r.errors);
  // command 8 bytes + Damiao reply 8 bytes at 1 kHz: 2 x 135 bits; NodeStatus (7 bytes + tail)
  // once a second: 160 bits.
  EXPECT_NEAR(r.load.fraction, (270e3 + 160) / 1e6, 1e-12);
  EXPECT_NEAR(r.load.device_fraction("joint[0] j1_17"), 0.27, 1e-12);
  EXPECT_EQ(r.load.verdict, gimbal::host::LoadVerdict::ok);
}

TEST(BusLoad, RawImuClassicIsSevenFramesAndFdOne) {
  const CanCheck classic = check(bus("status_rate_hz = 0") + gm(1) + imu());
  ASSERT_TRUE(classic.errors.empty()) << all(classic.errors);
  const gimbal::host::LoadItem* item = nullptr;
  for (const auto& it : classic.load.items)
    if (it.device == "imu (node 10)") item = &it;
  ASSERT_NE(item, nullptr);
  // 47-byte payload + 2 CRC bytes = 49 = 7 x 7, each with a tail byte: 7 full 8-byte extended frames.
  EXPECT_EQ(item->frames, 7u);
  EXPECT_EQ(item->bytes, 56u);
  EXPECT_DOUBLE_EQ(item->bits, 7 * 160.0);
  EXPECT_NEAR(item->fraction, 100 * 1120 / 1e6, 1e-12);

  const CanCheck fd = check("[bus]\nbitrate = 1000000\nfd = true\ndata_bitrate = 5000000\nfd_devices_ok = true\n" + gm(1) +
                            imu("fd = true"));
  ASSERT_TRUE(fd.errors.empty()) << all(fd.errors);
  item = nullptr;
  for (const auto& it : fd.load.items)
    if (it.device == "imu (node 10)") item = &it;
  ASSERT_NE(item, nullptr);
  // 48-byte payload (no tail array optimisation: a 6-bit covariance length) + tail = 49: one 64-byte FD frame.
  EXPECT_EQ(item->frames, 1u);
  EXPECT_EQ(item->bytes, 64u);
  // Extended, 64 bytes: nominal 36 + 8 + 13 = 57; data 517 + (floor(552 / 4) - 8 = 130) + 32 = 679.
  EXPECT_NEAR(item->bits, 57 + 679 / 5.0, 1e-9);
}

TEST(BusLoad, Gm6020SendsOneGroupFrameAndFeedbackAtOneKilohertz) {
  const CanCheck r = check("control_rate_hz = 500\n" + bus("status_rate_hz = 0") + gm(1) + gm(2) + gm(5));
  ASSERT_TRUE(r.errors.empty()) << all(r.errors);
  // groups 0x1FF and 0x2FF at 500 Hz, three feedbacks at 1 kHz, NodeStatus.
  EXPECT_NEAR(r.load.fraction, (2 * 500 * 135 + 3 * 1000 * 135 + 160) / 1e6, 1e-12);
}

// ---- the CLI ---------------------------------------------------------------------------------

#ifdef GIMBAL_CLI_EXE
struct Result {
  int status = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Result run(const std::vector<std::string>& args) {
  const fs::path dir = fs::temp_directory_path() / ("gimbal_can_check_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string cmd = std::string("'") + GIMBAL_CLI_EXE + "'";
  for (const auto& a : args) cmd += " '" + a + "'";
  cmd += " > '" + (dir / "out").string() + "' 2> '" + (dir / "err").string() + "'";
  const int rc = std::system(cmd.c_str());
  Result r;
  r.status = rc != -1 && WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = slurp(dir / "out");
  r.err = slurp(dir / "err");
  fs::remove_all(dir);
  return r;
}

fs::path write_temp(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / (std::to_string(::getpid()) + "_" + name);
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

TEST(CanCheckCli, ShippedConfigurationsPass) {
  for (const char* name : kShipped) {
    const Result r = run({"can", "check", (kConfigs / name).string()});
    EXPECT_EQ(r.status, 0) << name << "\n" << r.out << r.err;
    EXPECT_NE(r.out.find("total"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find(": valid"), std::string::npos) << r.err;
  }
}

TEST(CanCheckCli, JsonAgreesWithTheLibrary) {
  const fs::path file = kConfigs / "dm4310_3axis_dronecan_imu.toml";
  const Result r = run({"can", "check", file.string(), "--json"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const CanCheck lib = gimbal::host::check_can_config_file(file.string());
  EXPECT_EQ(j["valid"], true);
  EXPECT_EQ(j["joints"].size(), 3u);
  EXPECT_EQ(j["joints"][0]["driver"], "mit");
  EXPECT_EQ(j["imu"]["node_id"], 10);
  EXPECT_EQ(j["commands"]["frame"], "frd");  // the file's: DroneCAN's axes
  EXPECT_NE(run({"can", "check", file.string()}).out.find("axes frd (x forward, y right, z down)"), std::string::npos);
  EXPECT_NEAR(j["bus_load"]["load_percent"].get<double>(), std::round(lib.load.fraction * 1e4) / 100, 1e-9);
  EXPECT_EQ(j["bus_load"]["items"].size(), lib.load.items.size());
  EXPECT_EQ(j["bus_load"]["verdict"], "ok");
  EXPECT_TRUE(j["errors"].empty());
}

TEST(CanCheckCli, ExitCodes) {
  const fs::path warn = write_temp("warn.toml", "control_rate_hz = 1000\n" + bus() + mit(1, 0x11) + mit(2, 0x12) + mit(3, 0x13));
  Result r = run({"can", "check", warn.string()});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("warning: "), std::string::npos) << r.err;

  const fs::path bad = write_temp("bad.toml", bus() + gm(9));
  r = run({"can", "check", bad.string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("joint[0].id: must be in [1, 7]"), std::string::npos) << r.err;
  r = run({"can", "check", bad.string(), "--json"});
  EXPECT_EQ(r.status, 2);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["valid"], false);
  EXPECT_FALSE(j["errors"].empty());

  r = run({"can", "check", "/nonexistent/gimbal.toml"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("cannot open the configuration file"), std::string::npos) << r.err;

  const fs::path syntax = write_temp("syntax.toml", "[bus\n");
  r = run({"can", "check", syntax.string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find(":1: TOML syntax"), std::string::npos) << r.err;

  r = run({"can", "check"});
  EXPECT_GE(r.status, 100);  // CLI11: the file is required
  fs::remove(warn);
  fs::remove(bad);
  fs::remove(syntax);
}
#endif

}  // namespace
