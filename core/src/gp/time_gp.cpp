#include "gpmpc/core/gp/time_gp.hpp"

#include <algorithm>
#include <cmath>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {
namespace {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  throw_setup_error("GP set-up", parts...);
}

void check_positive_finite(double value, const char* name) {
  if (!std::isfinite(value) || value <= 0.0) fail(name, " must be positive and finite, got ", value);
}

}  // namespace

const char* to_string(GpExtrapolation e) noexcept {
  switch (e) {
    case GpExtrapolation::kHoldLast: return "hold_last";
    case GpExtrapolation::kRevertToPrior: return "revert_to_prior";
  }
  return "unknown";
}

std::vector<double> noise_variances_by_region(const std::vector<double>& times_s,
                                              const std::vector<NoiseRegion>& regions) {
  if (regions.empty()) fail("the noise region table is empty");
  for (std::size_t r = 0; r < regions.size(); ++r) {
    if (!std::isfinite(regions[r].start_s) && r > 0) fail("noise region ", r, " has a non-finite start time");
    if (r > 0 && !(regions[r].start_s > regions[r - 1].start_s))
      fail("noise regions must be sorted by strictly increasing start time: region ", r, " starts at ",
           regions[r].start_s, " s, after region ", r - 1, " at ", regions[r - 1].start_s, " s");
    check_positive_finite(regions[r].noise_std, "a noise region's standard deviation");
  }
  std::vector<double> variances(times_s.size());
  for (std::size_t i = 0; i < times_s.size(); ++i) {
    std::size_t r = 0;
    while (r + 1 < regions.size() && times_s[i] >= regions[r + 1].start_s) ++r;
    variances[i] = regions[r].noise_std * regions[r].noise_std;
  }
  return variances;
}

void validate(const GpSettings& settings, const GpTrainingData& data) {
  check_positive_finite(settings.sigma_f, "sigma_f");
  check_positive_finite(settings.length_scale_s, "the length scale l (seconds)");
  if (!std::isfinite(settings.prior_mean)) fail("the prior mean must be finite, got ", settings.prior_mean);
  const std::size_t n = data.times_s.size();
  if (n == 0) fail("the training data is empty");
  if (data.targets.size() != n || data.noise_variances.size() != n)
    fail("the training data has ", n, " times but ", data.targets.size(), " targets and ", data.noise_variances.size(),
         " noise variances");
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(data.times_s[i])) fail("training time ", i, " is not finite (", data.times_s[i], ")");
    if (!std::isfinite(data.targets[i])) fail("training target ", i, " is not finite (", data.targets[i], ")");
    if (!std::isfinite(data.noise_variances[i]) || data.noise_variances[i] <= 0.0)
      fail("noise variance ", i, " must be positive and finite, got ", data.noise_variances[i]);
    if (i > 0 && !(data.times_s[i] > data.times_s[i - 1])) {
      if (data.times_s[i] == data.times_s[i - 1])
        fail("training times must be strictly increasing: time ", i, " duplicates time ", i - 1, " (", data.times_s[i],
             " s)");
      fail("training times must be strictly increasing: time ", i, " (", data.times_s[i], " s) comes before time ",
           i - 1, " (", data.times_s[i - 1], " s)");
    }
  }
}

TimeGp::TimeGp(const GpSettings& settings, GpTrainingData data)
    : settings_(settings), kernel_(settings.sigma_f, settings.length_scale_s) {
  validate(settings, data);
  const std::size_t n = data.times_s.size();

  times_ = Eigen::Map<const Eigen::VectorXd>(data.times_s.data(), static_cast<Eigen::Index>(n));
  noise_variances_ = Eigen::Map<const Eigen::VectorXd>(data.noise_variances.data(), static_cast<Eigen::Index>(n));
  Eigen::MatrixXd gram(n, n);
  for (Eigen::Index j = 0; j < gram.cols(); ++j)
    for (Eigen::Index i = j; i < gram.rows(); ++i) gram(i, j) = kernel_.value(times_(i), times_(j));
  gram.diagonal() += noise_variances_;
  llt_.compute(gram);  // reads the lower triangle only
  if (llt_.info() != Eigen::Success)
    fail("K + D is not positive definite for ", n, " samples (sigma_f = ", settings.sigma_f,
         ", l = ", settings.length_scale_s, " s): the noise variances are too small for samples this close");
  alpha_ = Eigen::Map<const Eigen::VectorXd>(data.targets.data(), static_cast<Eigen::Index>(n)).array() -
           settings.prior_mean;
  llt_.solveInPlace(alpha_);
}

double TimeGp::clamp_time(double t_s) const noexcept {
  if (settings_.extrapolation == GpExtrapolation::kRevertToPrior) return t_s;
  return std::clamp(t_s, first_time_s(), last_time_s());
}

bool TimeGp::inside(double t_s) const noexcept {
  return settings_.extrapolation == GpExtrapolation::kRevertToPrior || (t_s >= first_time_s() && t_s <= last_time_s());
}

TimeGp::Columns TimeGp::columns(const Eigen::VectorXd& t_s, bool with_derivative) const {
  const Eigen::Index n = times_.size();
  const Eigen::Index q = t_s.size();
  Columns c;
  c.clamped.resize(q);
  c.inside.resize(q);
  for (Eigen::Index j = 0; j < q; ++j) {
    c.clamped(j) = clamp_time(t_s(j));
    c.inside(j) = inside(t_s(j)) ? 1.0 : 0.0;
  }
  c.whitened.resize(n, q);
  for (Eigen::Index j = 0; j < q; ++j)
    for (Eigen::Index i = 0; i < n; ++i) c.whitened(i, j) = kernel_.value(times_(i), c.clamped(j));
  llt_.matrixL().solveInPlace(c.whitened);
  if (with_derivative) {
    c.whitened_d.resize(n, q);
    for (Eigen::Index j = 0; j < q; ++j)
      for (Eigen::Index i = 0; i < n; ++i) c.whitened_d(i, j) = kernel_.d_second(times_(i), c.clamped(j));
    llt_.matrixL().solveInPlace(c.whitened_d);
  }
  return c;
}

double TimeGp::mean(double t_s) const {
  const double s = clamp_time(t_s);
  double m = settings_.prior_mean;
  for (Eigen::Index i = 0; i < times_.size(); ++i) m += kernel_.value(s, times_(i)) * alpha_(i);
  return m;
}

double TimeGp::velocity_mean(double t_s) const {
  if (!inside(t_s)) return 0.0;
  double v = 0.0;
  // ∂k(t, T_i)/∂t = ∂k(T_i, t)/∂t by symmetry of k.
  for (Eigen::Index i = 0; i < times_.size(); ++i) v += kernel_.d_second(times_(i), t_s) * alpha_(i);
  return v;
}

double TimeGp::variance(double t_s) const {
  return covariance(Eigen::VectorXd::Constant(1, t_s), Eigen::VectorXd::Constant(1, t_s))(0, 0);
}

double TimeGp::velocity_variance(double t_s) const {
  return velocity_covariance(Eigen::VectorXd::Constant(1, t_s), Eigen::VectorXd::Constant(1, t_s))(0, 0);
}

Eigen::VectorXd TimeGp::mean(const Eigen::VectorXd& t_s) const {
  Eigen::VectorXd m(t_s.size());
  for (Eigen::Index j = 0; j < t_s.size(); ++j) m(j) = mean(t_s(j));
  return m;
}

Eigen::VectorXd TimeGp::velocity_mean(const Eigen::VectorXd& t_s) const {
  Eigen::VectorXd v(t_s.size());
  for (Eigen::Index j = 0; j < t_s.size(); ++j) v(j) = velocity_mean(t_s(j));
  return v;
}

Eigen::MatrixXd TimeGp::covariance(const Eigen::VectorXd& a_s, const Eigen::VectorXd& b_s) const {
  const Columns a = columns(a_s, false);
  const Columns b = columns(b_s, false);
  Eigen::MatrixXd s(a_s.size(), b_s.size());
  for (Eigen::Index j = 0; j < s.cols(); ++j)
    for (Eigen::Index i = 0; i < s.rows(); ++i) s(i, j) = kernel_.value(a.clamped(i), b.clamped(j));
  s.noalias() -= a.whitened.transpose() * b.whitened;
  return s;
}

Eigen::MatrixXd TimeGp::velocity_covariance(const Eigen::VectorXd& a_s, const Eigen::VectorXd& b_s) const {
  const Columns a = columns(a_s, true);
  const Columns b = columns(b_s, true);
  Eigen::MatrixXd s(a_s.size(), b_s.size());
  for (Eigen::Index j = 0; j < s.cols(); ++j)
    for (Eigen::Index i = 0; i < s.rows(); ++i) s(i, j) = kernel_.d_first_d_second(a.clamped(i), b.clamped(j));
  s.noalias() -= a.whitened_d.transpose() * b.whitened_d;
  return a.inside.asDiagonal() * s * b.inside.asDiagonal();
}

Eigen::MatrixXd TimeGp::position_velocity_covariance(const Eigen::VectorXd& a_s, const Eigen::VectorXd& b_s) const {
  const Columns a = columns(a_s, false);
  const Columns b = columns(b_s, true);
  Eigen::MatrixXd s(a_s.size(), b_s.size());
  for (Eigen::Index j = 0; j < s.cols(); ++j)
    for (Eigen::Index i = 0; i < s.rows(); ++i) s(i, j) = kernel_.d_second(a.clamped(i), b.clamped(j));
  s.noalias() -= a.whitened.transpose() * b.whitened_d;
  return s * b.inside.asDiagonal();
}

double TimeGp::noise_variance(double t_s) const noexcept {
  const Eigen::Index n = times_.size();
  if (n == 1 || t_s <= times_(0)) return noise_variances_(0);
  if (t_s >= times_(n - 1)) return noise_variances_(n - 1);
  const double* begin = times_.data();
  const Eigen::Index hi = std::upper_bound(begin, begin + n, t_s) - begin;  // times_(hi-1) <= t < times_(hi)
  const double w = (t_s - times_(hi - 1)) / (times_(hi) - times_(hi - 1));
  return (1.0 - w) * noise_variances_(hi - 1) + w * noise_variances_(hi);
}

double TimeGp::velocity_noise_variance(double t_s) const noexcept {
  return noise_variance(t_s) * kernel_.inverse_length_scale_squared();
}

}  // namespace gpmpc::core
