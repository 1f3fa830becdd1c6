#include "gpmpc/sim/ode_arm.hpp"

#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <ode/ode.h>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/sim/arm_integrator.hpp"

namespace gpmpc::sim {
namespace {

using core::Matrix3;
using core::Vector3;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// A limited range must stay this far below one turn: ODE's stops act only
// within (−π, π), and a stop next to the wrap would be missed across it.
constexpr double kStopMarginRad = 0.05;
// Singular link inertias: the smallest principal moments are raised to this
// fraction of the largest (ODE's mass check wants a positive definite one).
constexpr double kInertiaFloor = 1e-6;

// ODE once per process; dCloseODE at exit.
class OdeLibrary {
 public:
  OdeLibrary() {
    if (dInitODE2(0) == 0) throw core::SetupError("ODE: dInitODE2 failed");
  }
  ~OdeLibrary() { dCloseODE(); }
  OdeLibrary(const OdeLibrary&) = delete;
  OdeLibrary& operator=(const OdeLibrary&) = delete;
};

void initialise_ode() { static const OdeLibrary library; }

void to_ode(const Matrix3& r, dMatrix3 out) noexcept {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out[4 * i + j] = r(i, j);
    out[4 * i + 3] = 0.0;
  }
}

Vector3 from_ode(const dReal* v) noexcept { return Vector3(v[0], v[1], v[2]); }

// The inertia about the COM ODE gets: the link's, with singular principal
// moments raised (see the header).
Matrix3 ode_inertia(const core::LinkInertial& link) {
  const Eigen::SelfAdjointEigenSolver<Matrix3> eigen(link.inertia_com_kgm2);
  Vector3 moments = eigen.eigenvalues();
  const double largest = moments.maxCoeff();
  const double floor = largest > 0.0 ? kInertiaFloor * largest : kInertiaFloor * link.mass_kg;
  bool raised = false;
  for (int i = 0; i < 3; ++i)
    if (moments(i) < floor) {
      moments(i) = floor;
      raised = true;
    }
  if (!raised) return link.inertia_com_kgm2;
  return eigen.eigenvectors() * moments.asDiagonal() * eigen.eigenvectors().transpose();
}

class OdeArm final : public SimulatedArm {
 public:
  OdeArm(const core::World& world, double control_period_s, const OdeArmSettings& settings) {
    core::validate(world);
    chain_ = core::true_arm_chain(world);
    core::validate(chain_);
    const std::string where = "ODE plant, arm " + (chain_.source.empty() ? chain_.name : chain_.source);
    nq_ = chain_.num_joints();
    if (nq_ > kMaxJoints)
      core::throw_setup_error(where.c_str(), "the chain has ", nq_, " joints, at most ", kMaxJoints);
    if (!(settings.steps_per_sim_step >= 1))
      core::throw_setup_error(where.c_str(), "steps_per_sim_step must be >= 1, got ", settings.steps_per_sim_step);
    if (!(settings.erp > 0.0 && settings.erp <= 1.0))
      core::throw_setup_error(where.c_str(), "erp must be in (0, 1], got ", settings.erp);
    if (!(settings.cfm >= 0.0 && std::isfinite(settings.cfm)))
      core::throw_setup_error(where.c_str(), "cfm must be finite and >= 0, got ", settings.cfm);
    substeps_per_period_ = whole_steps_per_period(control_period_s, world.sim_step_s);
    if (substeps_per_period_ < 1)
      core::throw_setup_error(where.c_str(), "the control period (", control_period_s,
                              " s) must be a whole number of sim steps (", world.sim_step_s, " s)");
    steps_per_sim_step_ = settings.steps_per_sim_step;
    ode_step_s_ = world.sim_step_s / steps_per_sim_step_;
    friction_nms_ = joint_array(world.viscous_friction_nms, nq_, 0.0, "viscous_friction_nms");

    centre_rad_.fill(0.0);
    for (int i = 0; i < nq_; ++i) {
      const core::ChainJoint& joint = chain_.joints[static_cast<std::size_t>(i)];
      const std::string what = where + ": joint " + std::to_string(i + 1) + " (" + joint.name + ")";
      if (joint.rotor_inertia_kgm2 != 0.0)
        core::throw_setup_error(what.c_str(), "has a rotor inertia of ", joint.rotor_inertia_kgm2,
                                " kg·m², which ODE's rigid bodies cannot represent (use the rk4 plant)");
      const bool has_min = std::isfinite(joint.position_min_rad), has_max = std::isfinite(joint.position_max_rad);
      if (has_min && has_max) {
        if (joint.position_max_rad - joint.position_min_rad >= kTwoPi - 2.0 * kStopMarginRad)
          core::throw_setup_error(what.c_str(), "its position limits [", joint.position_min_rad, ", ",
                                  joint.position_max_rad,
                                  "] span a turn or more; ODE's hinge stops cover less than one turn");
        centre_rad_[i] = 0.5 * (joint.position_min_rad + joint.position_max_rad);
      } else if (has_min) {
        centre_rad_[i] = joint.position_min_rad + 0.5 * kPi;
      } else if (has_max) {
        centre_rad_[i] = joint.position_max_rad - 0.5 * kPi;
      }
    }

    initialise_ode();
    world_ = dWorldCreate();
    dWorldSetGravity(world_, chain_.gravity_mps2(0), chain_.gravity_mps2(1), chain_.gravity_mps2(2));
    dWorldSetERP(world_, settings.erp);
    dWorldSetCFM(world_, settings.cfm);
    dWorldSetAutoDisableFlag(world_, 0);

    // Built at q = c (the centres), so that each hinge's angle is q − c.
    compute_kinematics(centre_rad_, nullptr);
    for (int i = 0; i < nq_; ++i) {
      const core::ChainJoint& joint = chain_.joints[static_cast<std::size_t>(i)];
      const std::string what = where + ": link " + std::to_string(i + 1) + " (" + joint.link_name + ")";
      const dBodyID body = dBodyCreate(world_);
      bodies_[i] = body;
      const Matrix3 inertia = ode_inertia(joint.link);
      dMass mass;
      dMassSetParameters(&mass, joint.link.mass_kg, 0.0, 0.0, 0.0, inertia(0, 0), inertia(1, 1), inertia(2, 2),
                         inertia(0, 1), inertia(0, 2), inertia(1, 2));
      if (dMassCheck(&mass) == 0) core::throw_setup_error(what.c_str(), "ODE refuses its mass and inertia");
      dBodySetMass(body, &mass);
    }
    place_bodies();
    for (int i = 0; i < nq_; ++i) {
      const core::ChainJoint& joint = chain_.joints[static_cast<std::size_t>(i)];
      const dJointID hinge = dJointCreateHinge(world_, nullptr);
      joints_[i] = hinge;
      // body1 the child, body2 the parent (0: the static world): a positive
      // torque turns the child positively about the axis.
      dJointAttach(hinge, bodies_[i], i == 0 ? nullptr : bodies_[i - 1]);
      const Vector3& o = joint_origin_[i];
      const Vector3& a = joint_axis_[i];
      dJointSetHingeAnchor(hinge, o(0), o(1), o(2));
      dJointSetHingeAxis(hinge, a(0), a(1), a(2));
      // Lo before Hi, each only when finite (ODE's defaults are ±infinity).
      if (std::isfinite(joint.position_min_rad))
        dJointSetHingeParam(hinge, dParamLoStop, joint.position_min_rad - centre_rad_[i]);
      if (std::isfinite(joint.position_max_rad))
        dJointSetHingeParam(hinge, dParamHiStop, joint.position_max_rad - centre_rad_[i]);
    }
    tool_in_body_m_ = chain_.tool_point_m - chain_.joints.back().link.com_m;

    // One step grows ODE's working memory to this world's size (it keeps
    // it); then back to rest at q = 0.
    dWorldStep(world_, ode_step_s_);
    JointArray zero{};
    reset(zero, zero);
  }

  ~OdeArm() override {
    if (world_ != nullptr) dWorldDestroy(world_);  // its bodies and joints with it
  }
  OdeArm(const OdeArm&) = delete;
  OdeArm& operator=(const OdeArm&) = delete;

  int num_joints() const noexcept override { return nq_; }

  void reset(const JointArray& q_rad, const JointArray& qd_radps) noexcept override {
    compute_kinematics(q_rad, &qd_radps);
    place_bodies();
    for (int i = 0; i < nq_; ++i) {
      // q − c = ODE's angle + 2π·turns.
      const double angle = dJointGetHingeAngle(joints_[i]);
      angle_rad_[i] = angle;
      turns_[i] = std::lround((q_rad[i] - centre_rad_[i] - angle) / kTwoPi);
    }
    substeps_ = 0;
    read_state();
  }

  void step(const JointArray& tau_nm) noexcept override {
    for (int s = 0; s < substeps_per_period_; ++s) substep(tau_nm);
  }

  void substep(const JointArray& tau_nm) noexcept override {
    for (int k = 0; k < steps_per_sim_step_; ++k) {
      for (int i = 0; i < nq_; ++i) {
        const double rate = dJointGetHingeAngleRate(joints_[i]);
        dJointAddHingeTorque(joints_[i], tau_nm[i] - friction_nms_[i] * rate);
      }
      const int ok = dWorldStep(world_, ode_step_s_);
      assert(ok != 0);  // 0 only when ODE could not grow its working memory
      (void)ok;
      count_turns();
    }
    ++substeps_;
    read_state();
  }

  bool hold_substep(double damping_nms, const TorqueLimits& limits, JointArray& tau_nm) noexcept override {
    JointArray gravity{};
    gravity_torques(gravity);
    JointArray tau{};
    for (int i = 0; i < nq_; ++i) tau[i] = gravity[i] - damping_nms * qd_[i];
    const bool clipped = clip_torque(tau, limits, nq_, tau_nm);
    substep(tau_nm);
    return clipped;
  }

  const JointArray& q_rad() const noexcept override { return q_; }
  const JointArray& qd_radps() const noexcept override { return qd_; }

  core::Vector3 tool_position() const noexcept override {
    dVector3 p;
    dBodyGetRelPointPos(bodies_[nq_ - 1], tool_in_body_m_(0), tool_in_body_m_(1), tool_in_body_m_(2), p);
    return from_ode(p);
  }

  std::int64_t substeps() const noexcept override { return substeps_; }
  int substeps_per_period() const noexcept override { return substeps_per_period_; }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  // Link frames, joint origins and axes, COM positions and, with qd, the
  // bodies' velocities at q (world frame), into the members below.
  void compute_kinematics(const JointArray& q_rad, const JointArray* qd_radps) noexcept {
    Matrix3 r = chain_.base_rotation;
    Vector3 p = chain_.base_position_m;
    for (int i = 0; i < nq_; ++i) {
      const core::ChainJoint& joint = chain_.joints[static_cast<std::size_t>(i)];
      const Matrix3 joint_rotation = r * joint.origin_rotation;
      joint_origin_[i] = p + r * joint.origin_position_m;
      joint_axis_[i] = joint_rotation * joint.axis;
      r = joint_rotation * Eigen::AngleAxisd(q_rad[i], joint.axis).toRotationMatrix();
      p = joint_origin_[i];
      link_rotation_[i] = r;
      com_[i] = p + r * joint.link.com_m;
    }
    for (int i = 0; i < nq_; ++i) {
      angular_velocity_[i].setZero();
      com_velocity_[i].setZero();
      if (qd_radps == nullptr) continue;
      for (int j = 0; j <= i; ++j) {
        const double rate = (*qd_radps)[j];
        angular_velocity_[i] += rate * joint_axis_[j];
        com_velocity_[i] += rate * joint_axis_[j].cross(com_[i] - joint_origin_[j]);
      }
    }
  }

  void place_bodies() noexcept {
    for (int i = 0; i < nq_; ++i) {
      const dBodyID body = bodies_[i];
      dMatrix3 rotation;
      to_ode(link_rotation_[i], rotation);
      dBodySetPosition(body, com_[i](0), com_[i](1), com_[i](2));
      dBodySetRotation(body, rotation);
      dBodySetLinearVel(body, com_velocity_[i](0), com_velocity_[i](1), com_velocity_[i](2));
      dBodySetAngularVel(body, angular_velocity_[i](0), angular_velocity_[i](1), angular_velocity_[i](2));
      dBodySetForce(body, 0.0, 0.0, 0.0);
      dBodySetTorque(body, 0.0, 0.0, 0.0);
    }
  }

  // After each ODE step: a jump of more than π in a hinge's wrapped angle
  // is a wrap (no joint turns half a turn in one ODE step).
  void count_turns() noexcept {
    for (int i = 0; i < nq_; ++i) {
      const double angle = dJointGetHingeAngle(joints_[i]);
      const double jump = angle - angle_rad_[i];
      if (jump > kPi) --turns_[i];
      if (jump < -kPi) ++turns_[i];
      angle_rad_[i] = angle;
    }
  }

  void read_state() noexcept {
    for (int i = 0; i < nq_; ++i) {
      q_[i] = centre_rad_[i] + angle_rad_[i] + kTwoPi * static_cast<double>(turns_[i]);
      qd_[i] = dJointGetHingeAngleRate(joints_[i]);
    }
  }

  void gravity_torques(JointArray& out) const noexcept {
    for (int i = 0; i < nq_; ++i) {
      dVector3 anchor, axis;
      dJointGetHingeAnchor(joints_[i], anchor);
      dJointGetHingeAxis(joints_[i], axis);
      const Vector3 o = from_ode(anchor), a = from_ode(axis);
      Vector3 moment = Vector3::Zero();
      for (int j = i; j < nq_; ++j) {
        dMass mass;
        dBodyGetMass(bodies_[j], &mass);
        moment += (from_ode(dBodyGetPosition(bodies_[j])) - o).cross(mass.mass * chain_.gravity_mps2);
      }
      out[i] = -a.dot(moment);
    }
  }

  core::JointChain chain_;
  int nq_ = 0;
  int substeps_per_period_ = 1;
  int steps_per_sim_step_ = 1;
  double ode_step_s_ = 1e-4;
  JointArray friction_nms_{};
  JointArray centre_rad_{};                   // c_i: joint i was built at q_i = c_i
  Vector3 tool_in_body_m_ = Vector3::Zero();  // the tool point in the last body's frame

  dWorldID world_ = nullptr;
  std::array<dBodyID, kMaxJoints> bodies_{};
  std::array<dJointID, kMaxJoints> joints_{};

  // compute_kinematics() output, world frame.
  std::array<Matrix3, kMaxJoints> link_rotation_{};
  std::array<Vector3, kMaxJoints> joint_origin_{};
  std::array<Vector3, kMaxJoints> joint_axis_{};
  std::array<Vector3, kMaxJoints> com_{};
  std::array<Vector3, kMaxJoints> angular_velocity_{};
  std::array<Vector3, kMaxJoints> com_velocity_{};

  JointArray angle_rad_{};                // ODE's wrapped hinge angles after the last ODE step
  std::array<long, kMaxJoints> turns_{};  // whole turns counted across the wrap
  JointArray q_{};                        // rad
  JointArray qd_{};                       // rad/s
  std::int64_t substeps_ = 0;
};

}  // namespace

std::unique_ptr<SimulatedArm> make_ode_arm(const core::World& world, double control_period_s,
                                           const OdeArmSettings& settings) {
  return std::make_unique<OdeArm>(world, control_period_s, settings);
}

}  // namespace gpmpc::sim
