// The plant compiled under the firmware discipline (-fno-exceptions -fno-rtti, EIGEN_NO_MALLOC):
// explicit instantiations of every member for float N = 3 and double N = 2, and a run function
// that the plant suite calls while counting heap calls.
#include "sim/plant/perturb.hpp"
#include "sim/plant/plant.hpp"

namespace gimbal::sim {
template class PlantSimulation<float, 3>;
template class PlantSimulation<double, 2>;
template class BaseMotionGenerator<float>;
template class ImuModel<float>;
template Model<float, 3> perturb_model<float, 3>(const Model<float, 3>&, const MismatchConfig<float>&, Rng&);

namespace freestanding {
/// Runs 0.2 s of a PD-held plant with every model switched on (vibration, gusts, a maneuver,
/// IMU noise and latency, motor lag and friction, a fault); returns the number of IMU samples read.
int run_plant(const Model<float, 3>& nominal) {
  Rng rng(3);
  const Model<float, 3> model = perturb_model(nominal, MismatchConfig<float>{}, rng);
  PlantConfig<float, 3> c;
  c.base.vibration.angular_rms = Vec3<float>(0.2f, 0.2f, 0.2f);
  c.base.vibration.linear_rms = Vec3<float>(2, 2, 2);
  c.base.gust.angle_rms = Vec3<float>(0.02f, 0.02f, 0.02f);
  Maneuver<float> m;
  m.kind = ManeuverKind::yaw_rate_step;
  m.amplitude = 0.5f;
  m.duration_s = 0.1f;
  c.base.add(m);
  c.imu.latency_s = 0.0015f;
  c.imu.gyro_bias_walk = 1e-4f;
  for (auto& mc : c.motor) {
    mc.bandwidth_hz = 300;
    mc.coulomb = 0.002f;
    mc.cogging = 0.001f;
  }
  c.add_fault(FaultConfig{FaultKind::imu_stop, 0, 0.05, 0.06, 1});
  static PlantSimulation<float, 3> plant(model, c);  // static: keep it off the caller's stack
  plant.reset(VecN<float, 3>::Zero(), VecN<float, 3>::Zero());
  hal::JointDrives<float, 3>& drives = plant.drives();
  hal::ImuSource<float>& imu = plant.imu();
  drives.enable();
  hal::JointStates<float, 3> s;
  hal::ImuSample<float> sample;
  int samples = 0;
  for (int k = 0; k < 200; ++k) {
    drives.read(s);
    VecN<float, 3> tau;
    for (int i = 0; i < 3; ++i) tau(i) = -2.0f * s[std::size_t(i)].position - 0.05f * s[std::size_t(i)].velocity;
    drives.command_torque(tau);
    plant.advance(1000000);
    samples += imu.read(sample) ? 1 : 0;
  }
  return samples;
}
}  // namespace freestanding
}  // namespace gimbal::sim
