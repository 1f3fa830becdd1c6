// The damped hold, τ = g(q) − K_d q̇: gravity compensated and every joint
// damped by the same K_d (N·m·s/rad). It is the one hold law of the
// system: the daemon's safe hold, the controller's fallback when it has no
// plan left, and the simulator's hold when commands stop. K_d is the
// configuration's [run] hold_damping_nms (config/README.md).
#pragma once

#include <Eigen/Core>

namespace gpmpc::core {

inline constexpr double kDefaultHoldDampingNms = 2.0;

// Writes the hold torque for the model's gravity torques at q and the
// joint velocities into tau_nm (sized like them); allocates nothing.
template <class Gravity, class Velocity, class Torque>
void damped_hold_torque(const Eigen::MatrixBase<Gravity>& gravity_nm, const Eigen::MatrixBase<Velocity>& qd_radps,
                        double damping_nms, Eigen::MatrixBase<Torque>& tau_nm) noexcept {
  tau_nm = gravity_nm - damping_nms * qd_radps;
}

}  // namespace gpmpc::core
