// The QEMU mps2-an386 image: the hover run of sim/targets/hover_run.hpp (the float control loop
// against the plant simulator compiled in, the shipped gimbal's model as generated constants).
// Prints the pointing-error summary and the instructions per tick (QEMU -icount shift=0: one
// instruction per nanosecond of virtual time; SysTick at 25 MHz counts one per 40
// instructions), and exits with status 0 when the run met its bound. tests/targets compares
// the summary with the host build of the same run (sim/targets/host).
#include "model_gimbal_yrp.hpp"
#include "semihosting.hpp"
#include "sim/targets/hover_run.hpp"

#include <cstdint>
#include <new>

namespace {

using gimbal::semihosting::Line;
namespace tg = gimbal::sim::targets;

volatile std::uint32_t& reg(std::uintptr_t a) { return *reinterpret_cast<volatile std::uint32_t*>(a); }
constexpr std::uintptr_t kSystCsr = 0xE000E010, kSystRvr = 0xE000E014, kSystCvr = 0xE000E018;
constexpr std::uint32_t kInstructionsPerCount = 40;

void systick_start() {
  reg(kSystRvr) = 0x00FFFFFF;
  reg(kSystCvr) = 0;
  reg(kSystCsr) = 5;  // enable, processor clock, no interrupt
  while (reg(kSystCvr) == 0) {
  }
}

// The plant and the controller are large: static storage, never the stack.
alignas(tg::HoverPlant) unsigned char g_plant_storage[sizeof(tg::HoverPlant)];
tg::HoverController g_controller;

}  // namespace

int image_main() {
  gimbal::semihosting::write("gimbal mps2-an386: float loop against the compiled-in plant\n");
  const gimbal::Model<tg::S, tg::kJoints> model = gimbal::generated::gimbal_yrp<tg::S>();
  auto* plant = new (g_plant_storage) tg::HoverPlant(model, tg::hover_plant_config());
  plant->reset(gimbal::VecN<tg::S, tg::kJoints>::Zero(), gimbal::VecN<tg::S, tg::kJoints>::Zero());
  systick_start();
  const tg::HoverSummary r = tg::run_hover(
      *plant, g_controller, model, [] { return reg(kSystCvr); },
      // counts between two readings of the 24-bit down-counter, as instructions
      [](std::uint32_t from, std::uint32_t to) { return std::uint64_t((from - to) & 0x00FFFFFFu) * kInstructionsPerCount; });
  if (r.refused != nullptr) {
    Line().str("controller configuration refused: ").str(r.refused).end();
    return 2;
  }
  Line().str("ticks ").i64(r.ticks).str(", active from tick ").i64(r.active_from).str(", scored ").i64(r.scored).end();
  Line().str("pointing error deg: rms ").fixed(r.rms_deg, 6).str(" max ").fixed(r.max_deg, 6).end();
  Line()
      .str("instructions per tick: min ")
      .u64(r.count_min)
      .str(" mean ")
      .u64(r.count_mean)
      .str(" max ")
      .u64(r.count_max)
      .str(" (+-40)")
      .end();
  Line().str(r.ok ? "result: ok" : "result: FAILED").end();
  return r.ok ? 0 : 1;
}
