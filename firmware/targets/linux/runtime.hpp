// The Linux runtime of a CAN-wired gimbal (gimbal-fw, docs/runtime.md): the CAN backend, the
// controller and its HAL loop on one bus, ticked by a timer or by the IMU's RawIMU transfers,
// with the bookkeeping the summary reports (period jitter, IMU-in to torque-out latency,
// supervisor events, bus-off recovery). OS code, but the tick path is allocation-free:
// everything it touches is sized at construction.
//
// Runtime is the per-tick part, driven by any CanBus and Clock (tests: the loopback network and
// a manual clock). run_loop() is the OS loop around it (absolute-deadline timer, or a wait on
// the bus for the next RawIMU with the timer deadline as the fallback).
#pragma once

#include "control/loop.hpp"
#include "drives/can_backend.hpp"
#include "hal/histogram.hpp"
#include "hal/linux/realtime.hpp"
#include "hal/lockstep.hpp"
#include "host/can_config.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace gimbal::runtime {

constexpr int kJoints = 3;
using Scalar = double;  // the companion board runs double
using Backend = hal::drives::CanBackend<Scalar, kJoints>;
using Controller = control::Controller<Scalar, kJoints>;
using Loop = control::ControlLoop<Scalar, kJoints>;
using hal::TimeNs;

/// What starts a tick: an absolute-deadline timer, each RawIMU transfer, or (test harness only)
/// the emulator's lockstep sync (hal/lockstep.hpp: simulated time, no real-time pacing).
enum class Trigger : std::uint8_t { timer = 0, imu = 1, lockstep = 2 };

struct Options {
  Trigger trigger = Trigger::timer;
  double duration_s = 0;  ///< run_loop: end after this long (0: until SIGINT/SIGTERM)
  bool bus_auto_recover = true;              ///< bus-off: ask the bus to recover()
  TimeNs bus_recover_interval_ns = 100'000'000;  ///< ... at most this often
  int max_frames_per_poll = 64;
};

/// Options from gimbal.toml's [runtime] table.
Options options_from(const host::CanConfig& config);

/// One change of the supervisor's state or reason.
struct SupervisorEvent {
  TimeNs t_ns = 0;  ///< since start()
  hal::Lifecycle state = hal::Lifecycle::inactive;
  control::FaultReason reason = control::FaultReason::none;
};

/// Bus-off as the runtime handled it.
struct BusOffStats {
  std::uint32_t entries = 0;          ///< ticks that found the bus bus-off after a tick that did not
  std::uint32_t recover_requests = 0; ///< recover() calls
  std::uint32_t recover_refused = 0;  ///< recover() returned other than ok
  std::uint32_t recoveries = 0;       ///< ticks that found the bus out of bus-off after one that found it in
  hal::BusStatus last_recover = hal::BusStatus::ok;
};

using Histogram = hal::DurationHistogram<16384, 1000>;

class Runtime {
 public:
  static constexpr std::size_t kMaxEvents = 256;

  /// Builds the backend and the controller from a loaded configuration and model. error()
  /// is non-empty when they refuse it (the runtime then must not run).
  Runtime(hal::CanBus& bus, hal::Clock& clock, const host::CanConfig& config, const Model<Scalar, kJoints>& model,
          const Options& options);
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  const std::string& error() const { return error_; }

  /// Asks the controller to go active (after its calibration at rest).
  void start();
  /// One tick: bus-off handling, poll (non-blocking), loop.step(), send_commands, then the
  /// bookkeeping (latency, events). No heap.
  void tick();
  /// Routes a frame received outside poll() (the IMU trigger waits on the bus itself);
  /// true when it completed a RawIMU transfer.
  bool route(const hal::ReceivedFrame& rf);
  /// Zero torque sent, then the drives' disable frames; the controller stops.
  void shutdown();

  Backend& backend() { return *backend_; }
  const Backend& backend() const { return *backend_; }
  Controller& controller() { return controller_; }
  const Controller& controller() const { return controller_; }
  Loop& loop() { return *loop_; }
  const hal::can::SystemConfig<Scalar, kJoints>& system() const { return system_; }
  const Options& options() const { return options_; }

  std::uint64_t ticks() const { return ticks_; }
  /// IMU transfer's last frame (bus receive stamp) to right after this tick's torque frames were sent.
  const Histogram& latency() const { return latency_; }
  const SupervisorEvent* events() const { return events_.data(); }
  std::size_t event_count() const { return event_count_; }
  std::uint32_t events_dropped() const { return events_dropped_; }
  const BusOffStats& bus_off() const { return bus_off_; }
  TimeNs started_ns() const { return start_ns_; }
  /// AngularCommands given to the controller (every mode), and ANGULAR_VELOCITY ones refused
  /// (a rate quaternion further than 0.05 from unit norm).
  std::uint32_t commands_applied() const { return commands_applied_; }
  std::uint32_t commands_refused() const { return commands_refused_; }
  /// Rates from ANGULAR_VELOCITY commands zeroed because no command followed within
  /// commands.rate_timeout_ms.
  std::uint32_t rate_timeouts() const { return rate_timeouts_; }

 private:
  hal::CanBus& bus_;
  hal::Clock& clock_;
  Options options_;
  hal::can::SystemConfig<Scalar, kJoints> system_{};
  std::unique_ptr<Backend> backend_;
  Controller controller_{};
  std::unique_ptr<Loop> loop_;
  std::string error_;

  std::uint64_t ticks_ = 0;
  Histogram latency_{};
  std::array<SupervisorEvent, kMaxEvents> events_{};
  std::size_t event_count_ = 0;
  std::uint32_t events_dropped_ = 0;
  hal::Lifecycle last_state_ = hal::Lifecycle::inactive;
  control::FaultReason last_reason_ = control::FaultReason::none;
  BusOffStats bus_off_{};
  bool was_bus_off_ = false;
  TimeNs last_recover_ns_ = -1;
  TimeNs start_ns_ = 0;
  std::uint32_t commands_applied_ = 0, commands_refused_ = 0, rate_timeouts_ = 0;
  bool bus_rate_held_ = false;  ///< a rate from an ANGULAR_VELOCITY command is being applied
  TimeNs bus_rate_ns_ = 0;      ///< the tick that applied it
};

/// What run_loop measured besides the Runtime's own figures.
struct LoopStats {
  Trigger trigger = Trigger::timer;
  double duration_s = 0;
  /// timer: |observed period - nominal| per wake-up (PeriodicTimer); imu: |tick interval - period|
  Histogram jitter{};
  /// timer: wake-up lateness after the deadline; imu: 0
  Histogram lateness{};
  std::uint64_t missed_deadlines = 0;  ///< timer: periods slept through; imu: fallback ticks (no RawIMU in time)
  std::uint64_t imu_ticks = 0;         ///< imu: ticks triggered by a RawIMU transfer
  int stop_signal = 0;                 ///< SIGINT / SIGTERM that ended the run, 0: the duration
  // lockstep only:
  const char* stopped_by = nullptr;    ///< "peer_ended", "peer_quiet" (no sync for the timeout), or null
  double simulated_s = 0;              ///< the last sync's time
  std::uint64_t repeated_syncs = 0;    ///< syncs for a time already ticked (our answer was lost): answered again
  hal::lockstep::PortCounters port{};
};

/// The port a lockstep run reads through (hal/lockstep.hpp): the Runtime's bus.
using LockstepPort = hal::lockstep::Port<1024>;

/// Runs the loop until the duration is over or SIGINT/SIGTERM (ShutdownSignal), then
/// rt.shutdown(). The bus is the runtime's (frames the IMU trigger receives go to rt.route()).
void run_loop(Runtime& rt, hal::CanBus& bus, LoopStats& stats);

/// Lockstep (test harness, docs/emulation.md): one tick per sync of the emulator (`gimbal
/// emulate --lockstep`), at the time it carries; the frames received since the previous sync
/// are released to the tick stamped with that time, and the tick is answered with a sync of
/// its own once its frames are sent. Ends when the simulated time reaches the duration (0:
/// never), the emulator sends its end (a sync of time -1), no sync comes for
/// peer_timeout_ns of wall time, or SIGINT/SIGTERM; then rt.shutdown(). The Runtime must have
/// been built on port and clock.
void run_lockstep(Runtime& rt, LockstepPort& port, hal::lockstep::Clock& clock, LoopStats& stats, TimeNs peer_timeout_ns);

/// The summary (docs/runtime.md) as one JSON object, or as text.
std::string summary_json(const Runtime& rt, const LoopStats& stats, const hal::posix::RealtimeStatus& rts);
std::string summary_text(const Runtime& rt, const LoopStats& stats, const hal::posix::RealtimeStatus& rts);

}  // namespace gimbal::runtime
