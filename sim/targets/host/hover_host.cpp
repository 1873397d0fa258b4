// The hover run of sim/targets/hover_run.hpp built for the host (float, the host compiler and
// libm): the reference the QEMU image's summary is checked against (tests/targets,
// m4f_plant_image). Prints the image's lines but the instruction count; exit status as the image.
#include "model_gimbal_yrp.hpp"
#include "sim/targets/hover_run.hpp"

#include <cstdint>
#include <cstdio>
#include <memory>

int main() {
  namespace tg = gimbal::sim::targets;
  const gimbal::Model<tg::S, tg::kJoints> model = gimbal::generated::gimbal_yrp<tg::S>();
  auto plant = std::make_unique<tg::HoverPlant>(model, tg::hover_plant_config());
  plant->reset(gimbal::VecN<tg::S, tg::kJoints>::Zero(), gimbal::VecN<tg::S, tg::kJoints>::Zero());
  auto controller = std::make_unique<tg::HoverController>();
  const tg::HoverSummary r = tg::run_hover(
      *plant, *controller, model, [] { return 0; }, [](int, int) { return std::uint64_t(0); });
  if (r.refused != nullptr) {
    std::printf("controller configuration refused: %s\n", r.refused);
    return 2;
  }
  std::printf("gimbal hover (host float): the run of the mps2-an386 image\n");
  std::printf("ticks %d, active from tick %d, scored %d\n", r.ticks, r.active_from, r.scored);
  std::printf("pointing error deg: rms %.6f max %.6f\n", static_cast<double>(r.rms_deg), static_cast<double>(r.max_deg));
  std::printf("result: %s\n", r.ok ? "ok" : "FAILED");
  return r.ok ? 0 : 1;
}
