#include "gpmpc/core/model/wam4_parameters.hpp"

#include <array>

namespace gpmpc::core {
namespace {

constexpr double kHalfPi = 1.5707963267948966;

// wam4.md §3: a, alpha, d, theta offset.
constexpr std::array<std::array<double, 4>, kWam4Joints> kDh{{
    {0.0, -kHalfPi, 0.0, 0.0},
    {0.0, kHalfPi, 0.0, 0.0},
    {0.045, -kHalfPi, 0.55, 0.0},
    {-0.045, kHalfPi, 0.0, 0.0},
}};

struct PrintedLink {
  double mass_kg;
  std::array<double, 3> com_m;  // in DH frame i
  // Lxx, Lyy, Lzz, Lxy, Lxz, Lyz as Barrett prints them (about the COM).
  std::array<double, 6> listed_kgm2;
};

// wam4.md §4 (Barrett AC-02, full precision).
constexpr std::array<PrintedLink, kWam4Joints> kLinks{{
    {10.76768767,
     {-0.00443422, 0.12189039, -0.00066489},
     {0.13488033, 0.11328369, 0.09046330, -0.00213041, -0.00012485, 0.00068555}},
    {3.87493756,
     {-0.00236983, 0.03105614, 0.01542114},
     {0.02140958, 0.01377875, 0.01558906, 0.00027172, 0.00002461, -0.00181920}},
    {1.80228141,
     {-0.03825858, 0.20750770, 0.00003309},
     {0.05911077, 0.00324550, 0.05927043, -0.00249612, 0.00000738, -0.00001767}},
    {1.06513649,
     {0.01095471, -0.00002567, 0.14053900},
     {0.01848577, 0.01891658, 0.00197517, 0.00000219, -0.00160868, 0.00000515}},
}};

// wam4.md §6: J2MPᵀ diag(drive inertia) J2MP, as Barrett's reflected values.
constexpr std::array<double, kWam4Joints> kRotorInertiaKgm2{0.20519, 0.188856, 0.066907, 0.034628};

}  // namespace

const char* to_string(Wam4ProductsOfInertia choice) noexcept {
  return choice == Wam4ProductsOfInertia::kPhysicalTensor ? "physical_tensor" : "as_printed_libbarrett";
}

const char* to_string(Wam4Tool choice) noexcept {
  return choice == Wam4Tool::kBarrettManual ? "barrett_manual_0.35m" : "libbarrett_toolplate_0.36m";
}

const char* to_string(Wam4RotorInertia choice) noexcept {
  return choice == Wam4RotorInertia::kNone ? "none" : "reflected_diagonal";
}

SerialArmParameters<kWam4Joints> wam4_parameters(const Wam4Options& options) {
  SerialArmParameters<kWam4Joints> p;
  const double product_sign = options.products_of_inertia == Wam4ProductsOfInertia::kPhysicalTensor ? -1.0 : 1.0;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kWam4Joints); ++i) {
    p.dh[i] = DhJoint{kDh[i][0], kDh[i][1], kDh[i][2], kDh[i][3]};
    const PrintedLink& link = kLinks[i];
    p.links[i].mass_kg = link.mass_kg;
    p.links[i].com_m = Vector3(link.com_m[0], link.com_m[1], link.com_m[2]);
    const auto& l = link.listed_kgm2;
    const double xy = product_sign * l[3];
    const double xz = product_sign * l[4];
    const double yz = product_sign * l[5];
    p.links[i].inertia_com_kgm2 << l[0], xy, xz,  //
        xy, l[1], yz,                             //
        xz, yz, l[2];
    p.rotor_inertia_kgm2(static_cast<Eigen::Index>(i)) =
        options.rotor_inertia == Wam4RotorInertia::kReflectedDiagonal ? kRotorInertiaKgm2[i] : 0.0;
  }
  const double tool_m = options.tool == Wam4Tool::kBarrettManual ? kWam4ToolLengthManualM : kWam4ToolLengthLibbarrettM;
  p.tool_point_m = Vector3(0.0, 0.0, tool_m);
  p.gravity_mps2 = Vector3(0.0, 0.0, -9.81);
  return p;
}

}  // namespace gpmpc::core
