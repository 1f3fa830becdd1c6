// gpmpc-bench-first-solve: the first solves of fresh ActiveSetQp objects in
// a new process, against their later solves, with the minor page faults of
// each: what the first solve of a process pays beyond the solve itself.
// Random problems of the controller's sizes (H = B B' + n I, unit row
// bounds), each object solving the same problem cold three times. Sizes:
//   planar  n = 40,  m = 120   (the planar hard problem, N = 20)
//   wam     n = 180, m = 495   (the WAM hard problem, N = 45)
//   relaxed n = 225, m = 810   (the WAM relaxed problem, after wam)
// Run it in a fresh process per measurement: only the first object of a
// process shows the effect. Prints JSON.
#include <sys/resource.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <random>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gpmpc/core/qp/active_set_qp.hpp"

namespace {

namespace core = gpmpc::core;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_THREAD, &usage);
  return usage.ru_minflt;
}

double us(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::micro>(b - a).count(); }

template <int kMaxN, int kMaxM>
json measure(const char* name, int objects) {
  constexpr int n = kMaxN, m = kMaxM;
  std::mt19937 rng(1);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd B(n, n), A(m, n);
  for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = normal(rng);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = normal(rng);
  const Eigen::MatrixXd H = B * B.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd g(n);
  for (int i = 0; i < n; ++i) g(i) = 10.0 * normal(rng);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -1e300), ub = -lb;
  const Eigen::VectorXd lba = Eigen::VectorXd::Constant(m, -1.0), uba = -lba;
  json out = json::array();
  for (int o = 0; o < objects; ++o) {
    const long faults_before = minor_faults();
    const auto t0 = Clock::now();
    auto qp = std::make_unique<core::ActiveSetQp<kMaxN, kMaxM>>(core::QpSettings{});
    const auto t1 = Clock::now();
    json solves = json::array();
    const long construction_faults = minor_faults() - faults_before;
    for (int s = 0; s < 3; ++s) {
      const long f0 = minor_faults();
      const auto a = Clock::now();
      qp->set_matrices(H, A);
      qp->set_vectors(g, lb, ub, lba, uba);
      qp->cold_start();
      const auto b = Clock::now();
      const auto& r = qp->solve();
      const auto c = Clock::now();
      solves.push_back({{"set_up_us", us(a, b)},
                        {"solve_us", us(b, c)},
                        {"iterations", r.iterations},
                        {"minor_faults", minor_faults() - f0}});
    }
    out.push_back(
        {{"construction_us", us(t0, t1)}, {"construction_minor_faults", construction_faults}, {"solves", solves}});
  }
  return json{{"size", name}, {"n", n}, {"m", m}, {"objects", out}};
}

}  // namespace

int main() {
  json sizes = json::array();
  sizes.push_back(measure<40, 120>("planar", 2));
  sizes.push_back(measure<180, 495>("wam", 2));
  sizes.push_back(measure<225, 810>("relaxed", 2));
  std::cout << json{{"benchmark", "gpmpc-bench-first-solve"}, {"timer", "steady_clock, microseconds"}, {"sizes", sizes}}
                   .dump(2)
            << std::endl;
  return 0;
}
