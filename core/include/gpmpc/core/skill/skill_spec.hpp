// A skill: everything that decides what the controller does, as plain data,
// and nothing else. The world it runs in (the true arm, the simulator's
// step and friction, the model error) is a World (world.hpp); the skill
// carries only the model of the arm the controller predicts with.
//
// The daemon reads one from a TOML file, the experiment runner builds the
// paper's from code (paper_skills.hpp); make_skill_controller() turns it
// into a running controller (the GP schedules and the MPC). Sizes that are
// compile-time in the controller (arm, horizon, number of tracked outputs)
// are checked against the supported combinations at set-up.
#pragma once

#include <string>
#include <vector>

#include "gpmpc/core/gp/horizon_schedule.hpp"
#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm_parameters.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/mpc/gp_mpc.hpp"
#include "gpmpc/core/qp/qp_types.hpp"

namespace gpmpc::core {

// The built-in arms, and an arm read from a file (a JointChain).
enum class ArmKind { kPlanar2, kWam4, kChain };

const char* to_string(ArmKind arm) noexcept;

// One tracked output (a joint angle, or a task coordinate of the tool point):
// its demonstration statistics and GP.
struct OutputSpec {
  std::string name;         // "q1", "y", … (for logs and plots)
  GpTrainingData training;  // times, mean targets, noise variances
  GpSettings gp;
  bool wrap_angle = false;                // joint space: a continuous joint
  double min = -MpcSettings<1, 1>::kInf;  // limit on this output (task space; joint space uses joint_min)
  double max = MpcSettings<1, 1>::kInf;
};

// The arm as the controller models it: its kind and the parameters its
// predictions use (controller_arm_model() derives them from a World).
struct ArmModel {
  ArmKind kind = ArmKind::kPlanar2;
  PlanarTwoLinkParameters planar;                             // kind == kPlanar2
  SerialArmParameters<kWam4Joints> wam4 = wam4_parameters();  // kind == kWam4
  JointChain chain;                                           // kind == kChain
};

int joint_count(const ArmModel& model) noexcept;
// "planar2", "wam4", or the arm file's robot name and path.
std::string describe(const ArmModel& model);
// The most torque each joint's actuator gives, N·m: a configuration's
// torque limits may not exceed it without saying so. The planar arm: the
// 40 N·m of the paper's experiments (shared/reference/planar2.md names no
// actuator); the WAM: the peak torques of OpenRAVE's model (wam4.md,
// "Velocity and torque limits"), above its continuous ratings; an arm
// file: its joints' effort limits (inf where it gives none).
std::vector<double> actuator_torque_limit_nm(const ArmModel& model);

// The limits of a skill built for an arm (the waypoint and demonstration
// bases): torque limits ± the actuators' (each joint of the chain must give
// an effort limit), joint limits the chain's position limits (none when no
// joint has one). Throws SetupError naming `context` and the joint.
struct SkillSpec;
void set_limits_from_arm(const JointChain& chain, const char* context, SkillSpec& spec);

struct SkillSpec {
  std::string name = "skill";
  ArmModel model;
  TrackingSpace space = TrackingSpace::kJoint;
  std::vector<int> task_rows;       // task space: tool-point world rows (0 x, 1 y, 2 z)
  std::vector<OutputSpec> outputs;  // one per tracked output
  int horizon = 20;                 // N
  double period_s = 0.01;           // Δt
  double duration_s = 8.0;          // skill length; the schedule covers it
  HorizonCovariance covariance = HorizonCovariance::kFull;

  // Controller (MpcSettings), per joint where a vector.
  double position_weight = 1.0;
  double velocity_weight = 1.0;
  std::vector<double> torque_weight;  // diag R_τ
  double joint_velocity_damping = 0.0;
  double acceleration_regularisation = 0.0;
  std::vector<double> torque_min_nm, torque_max_nm;
  std::vector<double> joint_min_rad, joint_max_rad;  // empty: none
  double velocity_weight_outside_limits = 1.0;
  double slack_linear_weight = 1e4;
  double slack_quadratic_weight = 1e2;
  bool disturbance_observer = false;
  double disturbance_gain = 0.5;
  QpSettings qp;

  // Beyond the paper (MpcSettings): a cost on the torque's change and a
  // limit on the applied torque's rate, per joint (empty: none), and the
  // model's parameters estimated online (needs the arm as a chain; the
  // planar arm then runs as SerialArm<2> instead of its closed form).
  std::vector<double> torque_rate_weight;      // diag R_Δ, 1/(N·m)²
  std::vector<double> torque_rate_limit_nmps;  // N·m/s, inf: none
  bool adaptive_model = false;
  ParameterEstimatorSettings adaptive;  // its period_s is the skill's

  // The start state: where the skill begins (the simulator starts the arm
  // there; the daemon warms its controller up on it).
  std::vector<double> q0_rad, qd0_radps;
};

// The longest schedule a skill may have, in control periods (duration_s /
// period_s): 10^6, 2.8 hours at 100 Hz. Every count derived from the two
// then fits an int with room to spare.
inline constexpr double kMaxSkillSteps = 1e6;
// The slowest control period, s.
inline constexpr double kMaxControlPeriodS = 1.0;

// Throws SetupError naming the first problem: sizes that disagree with the
// arm or each other, a horizon or output count the controller is not built
// for, non-finite or out-of-order limits, a period above
// kMaxControlPeriodS, a skill of more than kMaxSkillSteps periods, and so
// on. GP and schedule validation happen when they are built.
void validate(const SkillSpec& spec);

// The (joints, outputs, N) combinations compiled in, as text for errors,
// with the build option that adds one.
std::string supported_controller_shapes();

}  // namespace gpmpc::core
