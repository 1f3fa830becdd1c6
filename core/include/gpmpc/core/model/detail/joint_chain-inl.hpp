// Template bodies of joint_chain.hpp; included by it only.
#pragma once

#include <cmath>
#include <cstddef>

namespace gpmpc::core {
namespace chain_detail {

inline Matrix3 rotation_x(Scalar angle) {
  const Scalar c = std::cos(angle), s = std::sin(angle);
  Matrix3 r;
  r << 1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c;
  return r;
}

inline Matrix3 rotation_z(Scalar angle) {
  const Scalar c = std::cos(angle), s = std::sin(angle);
  Matrix3 r;
  r << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return r;
}

}  // namespace chain_detail

template <int Nq>
JointChain joint_chain_from_dh(const SerialArmParameters<Nq>& dh, const std::string& name) {
  // DH frame i = DH frame i-1 · Rz(q_i + θ_i) · G_i with G_i = Tz(d_i) Tx(a_i)
  // Rx(α_i); link i's chain frame L_i = DH frame i-1 · Rz(θ_i + q_i), so
  // L_i = L_{i-1} · G_{i-1} · Rz(θ_i) · Rz(q_i) and DH frame i = L_i · G_i.
  JointChain chain;
  chain.name = name;
  chain.joints.resize(static_cast<std::size_t>(Nq));
  Matrix3 previous_rotation = Matrix3::Identity();  // R(G_{i-1})
  Vector3 previous_position = Vector3::Zero();      // p(G_{i-1})
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const DhJoint& row = dh.dh[i];
    ChainJoint& joint = chain.joints[i];
    joint.name = "joint" + std::to_string(i + 1);
    joint.link_name = "link" + std::to_string(i + 1);
    joint.origin_rotation = previous_rotation * chain_detail::rotation_z(row.theta_offset_rad);
    joint.origin_position_m = previous_position;
    joint.axis = Vector3::UnitZ();
    const Matrix3 g_rotation = chain_detail::rotation_x(row.alpha_rad);
    const Vector3 g_position(row.a_m, 0.0, row.d_m);
    const LinkInertial& body = dh.links[i];
    joint.link.mass_kg = body.mass_kg;
    joint.link.com_m = g_position + g_rotation * body.com_m;
    joint.link.inertia_com_kgm2 = g_rotation * body.inertia_com_kgm2 * g_rotation.transpose();
    joint.rotor_inertia_kgm2 = dh.rotor_inertia_kgm2(static_cast<Eigen::Index>(i));
    previous_rotation = g_rotation;
    previous_position = g_position;
  }
  chain.base_rotation = dh.base_rotation;
  chain.base_position_m = dh.base_position_m;
  chain.tool_point_m = previous_position + previous_rotation * dh.tool_point_m;
  chain.tool_link = "tool";
  chain.gravity_mps2 = dh.gravity_mps2;
  return chain;
}

}  // namespace gpmpc::core
