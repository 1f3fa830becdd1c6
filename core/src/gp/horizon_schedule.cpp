#include "gpmpc/core/gp/horizon_schedule.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace gpmpc::core {
namespace {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  throw_setup_error("GP horizon schedule", parts...);
}

// Schedules larger than this are a configuration mistake, not a skill.
constexpr std::size_t kMaxScheduleBytes = std::size_t{4} << 30;
// Grid columns whitened (L⁻¹ k(T, ·)) at a time: bounds the transient memory.
constexpr Eigen::Index kColumnBlock = 512;

// The condition numbers met over a schedule, summarised.
class RangeTracker {
 public:
  void add(double value) { values_.push_back(value); }
  ConditionRange range() {
    if (values_.empty()) return {};
    std::sort(values_.begin(), values_.end());
    return {values_.front(), values_[values_.size() / 2], values_.back()};
  }

 private:
  std::vector<double> values_;
};

// Condition number of a symmetric matrix from its eigenvalues, as
// λmax / |λmin|; *nonpositive tells that λmin came out <= 0 (a numerically
// singular matrix, whatever the ratio says).
double condition_number(const Eigen::MatrixXd& symmetric, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>& eig,
                        bool* nonpositive) {
  eig.compute(symmetric, Eigen::EigenvaluesOnly);
  const double lo = eig.eigenvalues()(0);
  const double hi = eig.eigenvalues()(eig.eigenvalues().size() - 1);
  *nonpositive = !(lo > 0.0);
  return lo == 0.0 ? std::numeric_limits<double>::infinity() : std::abs(hi / lo);
}

// Posterior covariances of nearby grid points, kept as bands:
// band(j, d) = cov(x(t_j), x(t_{j+d})) for d in [0, width).
struct Bands {
  Eigen::MatrixXd position;  // grid × width
  Eigen::MatrixXd velocity;  // grid × width
};

Bands latent_bands(const TimeGp& gp, const Eigen::VectorXd& grid_times, int width) {
  const Eigen::Index g = grid_times.size();
  const SquaredExponentialKernel& k = gp.kernel();
  Bands bands{Eigen::MatrixXd::Zero(g, width), Eigen::MatrixXd::Zero(g, width)};
  for (Eigen::Index first = 0; first < g; first += kColumnBlock) {
    // The block's own columns plus the width - 1 that follow, which its
    // bands reach into.
    const Eigen::Index own = std::min(kColumnBlock, g - first);
    const Eigen::Index span = std::min<Eigen::Index>(own + width - 1, g - first);
    const TimeGp::Columns c = gp.columns(grid_times.segment(first, span), true);
    for (Eigen::Index j = 0; j < own; ++j) {
      for (Eigen::Index d = 0; d < width && j + d < span; ++d) {
        const Eigen::Index i = j + d;
        const double a = c.clamped(j);
        const double b = c.clamped(i);
        bands.position(first + j, d) = k.value(a, b) - c.whitened.col(j).dot(c.whitened.col(i));
        bands.velocity(first + j, d) =
            c.inside(j) * c.inside(i) * (k.d_first_d_second(a, b) - c.whitened_d.col(j).dot(c.whitened_d.col(i)));
      }
    }
  }
  return bands;
}

// The window of a band over grid indices [first, first + n).
void window_from_band(const Eigen::MatrixXd& band, Eigen::Index first, Eigen::Index n, Eigen::MatrixXd& out) {
  for (Eigen::Index b = 0; b < n; ++b)
    for (Eigen::Index a = b; a < n; ++a) out(a, b) = out(b, a) = band(first + b, a - b);
}

// The grid and horizon checks that computed and restored schedules share.
void check_shape(const HorizonGrid& grid, int horizon) {
  if (!std::isfinite(grid.period_s) || grid.period_s <= 0.0)
    fail("the control period must be positive and finite, got ", grid.period_s, " s");
  if (!std::isfinite(grid.start_s)) fail("the start time must be finite, got ", grid.start_s);
  if (grid.num_steps < 1) fail("the grid needs at least one control step, got ", grid.num_steps);
  if (horizon < 1 || horizon > kMaxHorizon) fail("the horizon must be in [1, ", kMaxHorizon, "], got ", horizon);
  const std::size_t steps = static_cast<std::size_t>(grid.num_steps);
  const std::size_t n = static_cast<std::size_t>(horizon);
  const std::size_t bytes = steps * n * (4 + 2 * n) * sizeof(double);
  if (bytes > kMaxScheduleBytes)
    fail("a schedule of ", grid.num_steps, " steps with horizon ", horizon, " needs ", bytes >> 20,
         " MiB, more than the ", kMaxScheduleBytes >> 20, " MiB allowed: shorten the skill or the horizon");
}

std::atomic<std::uint64_t> precomputed{0};

}  // namespace

const char* to_string(HorizonCovariance c) noexcept {
  switch (c) {
    case HorizonCovariance::kFull: return "full";
    case HorizonCovariance::kDiagonal: return "diagonal";
  }
  return "unknown";
}

ObservationCovariances observation_covariances(const TimeGp& gp, const Eigen::VectorXd& times_s) {
  ObservationCovariances c{gp.covariance(times_s, times_s), gp.velocity_covariance(times_s, times_s)};
  for (Eigen::Index i = 0; i < times_s.size(); ++i) {
    c.position(i, i) += gp.noise_variance(times_s(i));
    c.velocity(i, i) += gp.velocity_noise_variance(times_s(i));
  }
  return c;
}

const char* to_string(ScheduleArray array) noexcept {
  switch (array) {
    case ScheduleArray::kPositionMean: return "position mean";
    case ScheduleArray::kVelocityMean: return "velocity mean";
    case ScheduleArray::kPositionStd: return "position std";
    case ScheduleArray::kVelocityStd: return "velocity std";
    case ScheduleArray::kPositionPrecision: return "position precision";
    case ScheduleArray::kVelocityPrecision: return "velocity precision";
  }
  return "unknown";
}

std::size_t values_per_step(ScheduleArray array, int horizon) noexcept {
  const std::size_t n = horizon > 0 ? static_cast<std::size_t>(horizon) : 0;
  return array == ScheduleArray::kPositionPrecision || array == ScheduleArray::kVelocityPrecision ? n * n : n;
}

std::uint64_t HorizonScheduleData::precomputed_count() noexcept { return precomputed.load(); }

HorizonScheduleData::HorizonScheduleData(const TimeGp& gp, const HorizonGrid& grid, int horizon,
                                         const HorizonScheduleOptions& options)
    : grid_(grid), horizon_(horizon), options_(options) {
  check_shape(grid, horizon);
  if (grid.start_s < gp.first_time_s() - 1e-9)
    fail("the grid starts at ", grid.start_s, " s, before the first training time ", gp.first_time_s(),
         " s: are the demonstrations' times and the skill's clock on the same origin?");
  const std::size_t steps = static_cast<std::size_t>(grid.num_steps);
  const std::size_t n = static_cast<std::size_t>(horizon);

  position_mean_.resize(steps * n);
  velocity_mean_.resize(steps * n);
  position_std_.resize(steps * n);
  velocity_std_.resize(steps * n);
  position_precision_.resize(steps * n * n);
  velocity_precision_.resize(steps * n * n);

  // Grid point j is at start + j·Δt; step k's horizon covers points k+1 … k+N.
  const Eigen::Index grid_points = grid.num_steps + horizon;
  Eigen::VectorXd grid_times(grid_points);
  for (Eigen::Index j = 0; j < grid_points; ++j) grid_times(j) = grid.start_s + static_cast<double>(j) * grid.period_s;
  const Bands bands = latent_bands(gp, grid_times, horizon);
  const Eigen::VectorXd grid_mean = gp.mean(grid_times);
  const Eigen::VectorXd grid_velocity_mean = gp.velocity_mean(grid_times);
  Eigen::VectorXd position_noise(grid_points), velocity_noise(grid_points);
  for (Eigen::Index j = 0; j < grid_points; ++j) {
    position_noise(j) = gp.noise_variance(grid_times(j));
    velocity_noise(j) = gp.velocity_noise_variance(grid_times(j));
  }

  const Eigen::Index w = horizon;
  Eigen::MatrixXd latent(w, w), covariance(w, w), precision(w, w);
  Eigen::LLT<Eigen::MatrixXd> llt(w);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(w);
  RangeTracker position_range, velocity_range, latent_position_range, latent_velocity_range;
  const bool full = options.covariance == HorizonCovariance::kFull;

  struct Kind {
    const Eigen::MatrixXd& band;
    const Eigen::VectorXd& mean;
    const Eigen::VectorXd& noise;
    std::vector<double>& mean_out;
    std::vector<double>& std_out;
    std::vector<double>& precision_out;
    RangeTracker& range;
    RangeTracker& latent_range;
    int& latent_nonpositive;
    const char* name;
  };
  Kind kinds[] = {
      {bands.position, grid_mean, position_noise, position_mean_, position_std_, position_precision_, position_range,
       latent_position_range, conditioning_.latent_position_nonpositive, "position"},
      {bands.velocity, grid_velocity_mean, velocity_noise, velocity_mean_, velocity_std_, velocity_precision_,
       velocity_range, latent_velocity_range, conditioning_.latent_velocity_nonpositive, "velocity"},
  };

  for (Kind& kind : kinds) {
    for (int step = 0; step < grid.num_steps; ++step) {
      const Eigen::Index first = step + 1;
      const std::size_t v_offset = static_cast<std::size_t>(step) * n;
      const std::size_t m_offset = v_offset * n;
      Eigen::Map<Eigen::VectorXd>(kind.mean_out.data() + v_offset, w) = kind.mean.segment(first, w);
      window_from_band(kind.band, first, w, latent);
      if (options.report_latent_conditioning) {
        bool nonpositive = false;
        kind.latent_range.add(condition_number(latent, eig, &nonpositive));
        if (nonpositive) ++kind.latent_nonpositive;
      }
      covariance = latent;
      covariance.diagonal() += kind.noise.segment(first, w);
      // Latent variances may come out a rounding error below zero.
      Eigen::Map<Eigen::VectorXd> std_out(kind.std_out.data() + v_offset, w);
      std_out = covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
      Eigen::Map<Eigen::MatrixXd> precision_out(kind.precision_out.data() + m_offset, w, w);
      if (full) {
        bool nonpositive = false;
        const double cond = condition_number(covariance, eig, &nonpositive);
        llt.compute(covariance);
        if (nonpositive || llt.info() != Eigen::Success)
          fail("the ", kind.name, " covariance of step ", step, " (t = ", step_time_s(step),
               " s) is not positive definite even with the noise variance added");
        kind.range.add(cond);
        precision.setIdentity();
        llt.solveInPlace(precision);
        // Symmetric to the last bit, so that the condensed Hessian is too.
        precision_out = 0.5 * (precision + precision.transpose());
      } else {
        const Eigen::VectorXd d = covariance.diagonal();
        if (!(d.minCoeff() > 0.0))
          fail("the ", kind.name, " variance of step ", step, " is not positive even with the noise added");
        kind.range.add(d.maxCoeff() / d.minCoeff());
        precision_out.setZero();
        precision_out.diagonal() = d.cwiseInverse();
      }
    }
  }
  conditioning_.position = position_range.range();
  conditioning_.velocity = velocity_range.range();
  conditioning_.latent_reported = options.report_latent_conditioning;
  if (options.report_latent_conditioning) {
    conditioning_.latent_position = latent_position_range.range();
    conditioning_.latent_velocity = latent_velocity_range.range();
  }
  ++precomputed;
}

HorizonScheduleData HorizonScheduleData::restore(HorizonScheduleParts parts) {
  check_shape(parts.grid, parts.horizon);
  if (parts.options.covariance != HorizonCovariance::kFull && parts.options.covariance != HorizonCovariance::kDiagonal)
    fail("unknown covariance form ", static_cast<int>(parts.options.covariance));
  if (parts.conditioning.latent_position_nonpositive < 0 || parts.conditioning.latent_velocity_nonpositive < 0)
    fail("negative counts of latent windows that are not positive definite");
  HorizonScheduleData data(parts.grid, parts.horizon, parts.options);
  data.conditioning_ = parts.conditioning;
  const std::size_t steps = static_cast<std::size_t>(parts.grid.num_steps);
  for (int a = 0; a < kScheduleArrayCount; ++a) {
    const auto which = static_cast<ScheduleArray>(a);
    std::vector<double>& values = parts.arrays[a];
    const std::size_t expected = steps * values_per_step(which, parts.horizon);
    if (values.size() != expected)
      fail("the ", to_string(which), " array holds ", values.size(), " values, ", parts.grid.num_steps,
           " steps with horizon ", parts.horizon, " need ", expected);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) fail("the ", to_string(which), " array's value ", i, " is not finite");
      if ((which == ScheduleArray::kPositionStd || which == ScheduleArray::kVelocityStd) && values[i] < 0.0)
        fail("the ", to_string(which), " array's value ", i, " is negative: ", values[i]);
    }
    // A precision matrix's diagonal is positive (it inverts a covariance
    // with the noise on its diagonal): a file that says otherwise would give
    // the QP an indefinite Hessian.
    if (which == ScheduleArray::kPositionPrecision || which == ScheduleArray::kVelocityPrecision) {
      const std::size_t n = static_cast<std::size_t>(parts.horizon);
      for (std::size_t k = 0; k < steps; ++k)
        for (std::size_t d = 0; d < n; ++d)
          if (!(values[k * n * n + d * n + d] > 0.0))
            fail("the ", to_string(which), " array's diagonal entry ", d, " of step ", k,
                 " is not positive: ", values[k * n * n + d * n + d]);
    }
  }
  data.position_mean_ = std::move(parts.arrays[static_cast<int>(ScheduleArray::kPositionMean)]);
  data.velocity_mean_ = std::move(parts.arrays[static_cast<int>(ScheduleArray::kVelocityMean)]);
  data.position_std_ = std::move(parts.arrays[static_cast<int>(ScheduleArray::kPositionStd)]);
  data.velocity_std_ = std::move(parts.arrays[static_cast<int>(ScheduleArray::kVelocityStd)]);
  data.position_precision_ = std::move(parts.arrays[static_cast<int>(ScheduleArray::kPositionPrecision)]);
  data.velocity_precision_ = std::move(parts.arrays[static_cast<int>(ScheduleArray::kVelocityPrecision)]);
  return data;
}

const std::vector<double>& HorizonScheduleData::array(ScheduleArray which) const noexcept {
  switch (which) {
    case ScheduleArray::kPositionMean: return position_mean_;
    case ScheduleArray::kVelocityMean: return velocity_mean_;
    case ScheduleArray::kPositionStd: return position_std_;
    case ScheduleArray::kVelocityStd: return velocity_std_;
    case ScheduleArray::kPositionPrecision: return position_precision_;
    case ScheduleArray::kVelocityPrecision: break;
  }
  return velocity_precision_;
}

std::size_t HorizonScheduleData::memory_bytes() const noexcept {
  return (position_mean_.size() + velocity_mean_.size() + position_std_.size() + velocity_std_.size() +
          position_precision_.size() + velocity_precision_.size()) *
         sizeof(double);
}

}  // namespace gpmpc::core
