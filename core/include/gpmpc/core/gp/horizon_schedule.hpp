// The GP cost schedule: for every control step, the statistics of one
// tracked variable over the MPC horizon, precomputed at start-up so that the
// control loop only reads them.
//
// Control step k runs at t_k = start_s + k·period_s; its horizon is the grid
// t_k + period_s, ..., t_k + N·period_s (it starts one period ahead: the
// state at t_k is measured, not decided). For each step the schedule holds
// the position and velocity means over the horizon (N each), their standard
// deviations, and the N×N precision matrices Σ⁻¹ the condensed cost
// ½ (X - x̄)ᵀ Σ⁻¹ (X - x̄) needs.
//
// Which covariance is inverted. The latent posterior covariance of a smooth
// GP on a fine grid is numerically singular (condition numbers of 1e9–1e18,
// slightly negative computed eigenvalues). The schedule inverts the
// covariance of an observation instead, the posterior plus the noise variance
// on the diagonal, σn²(t) for positions and σn²(t)/l² for velocities
// (TimeGp::noise_variance, velocity_noise_variance). The added diagonal
// bounds the condition number by 1 + λmax/σn²; conditioning() reports the
// range actually met over the whole schedule (and, on request, that of the
// latent covariance for comparison).
//
// HorizonCovariance::kDiagonal keeps only the diagonal of that covariance
// (the variables at different horizon steps treated as independent): it
// tracks a constant offset more tightly than the full covariance, which lets
// a correlated offset through cheaply. Both are legitimate.
//
// Past the last control step a read returns the last step's window; past
// the training data the GP's extrapolation rule (TimeGp) applies.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/gp/time_gp.hpp"
#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

inline constexpr int kMaxHorizon = 100;

enum class HorizonCovariance { kFull, kDiagonal };

const char* to_string(HorizonCovariance c) noexcept;

struct HorizonGrid {
  double start_s = 0.0;    // time of control step 0, s
  double period_s = 0.01;  // control period Δt, s
  int num_steps = 1;       // control steps covered (the skill's duration / Δt + 1)
};

struct HorizonScheduleOptions {
  HorizonCovariance covariance = HorizonCovariance::kFull;
  // Also eigen-decompose the latent (noise-free) windows to report their
  // conditioning. Diagnostics only; roughly doubles the precomputation.
  bool report_latent_conditioning = false;
};

struct ConditionRange {
  double min = 0.0;
  double median = 0.0;
  double max = 0.0;
};

struct ScheduleConditioning {
  // Condition numbers of the matrices that are inverted (what the cost uses).
  ConditionRange position;
  ConditionRange velocity;
  // Only with report_latent_conditioning: the latent posterior windows, as
  // λmax / |λmin|. Windows whose smallest computed eigenvalue is <= 0 (not
  // positive definite in floating point) are counted as well.
  bool latent_reported = false;
  ConditionRange latent_position;
  ConditionRange latent_velocity;
  int latent_position_nonpositive = 0;
  int latent_velocity_nonpositive = 0;
};

// The covariances the schedule inverts, computed directly at arbitrary times
// (set-up and diagnostics; allocates): latent posterior + σn²(t) on the
// diagonal for positions, + σn²(t)/l² for velocities.
struct ObservationCovariances {
  Eigen::MatrixXd position;
  Eigen::MatrixXd velocity;
};
ObservationCovariances observation_covariances(const TimeGp& gp, const Eigen::VectorXd& times_s);

// The six arrays of a schedule, in the order HorizonScheduleParts holds
// them; each is num_steps windows, of N values (means, deviations) or of a
// column-major N×N matrix (precisions).
enum class ScheduleArray {
  kPositionMean,
  kVelocityMean,
  kPositionStd,
  kVelocityStd,
  kPositionPrecision,
  kVelocityPrecision
};
inline constexpr int kScheduleArrayCount = 6;
const char* to_string(ScheduleArray array) noexcept;
// Values per control step of an array: N, or N·N for the precisions.
std::size_t values_per_step(ScheduleArray array, int horizon) noexcept;

// A schedule taken apart: what HorizonScheduleData::restore() puts back
// together, exactly, without the GP (a schedule saved with its skill,
// setup/skill_file.hpp).
struct HorizonScheduleParts {
  HorizonGrid grid;
  int horizon = 0;
  HorizonScheduleOptions options;
  ScheduleConditioning conditioning;
  std::vector<double> arrays[kScheduleArrayCount];  // indexed by ScheduleArray
};

// Horizon-size-agnostic precomputation and storage; HorizonSchedule<N> is the
// fixed-size view the controller uses.
class HorizonScheduleData {
 public:
  // Throws SetupError on a grid that does not fit: a non-positive or
  // non-finite period or start, fewer than one step, a horizon outside
  // [1, kMaxHorizon], a start before the first training time, or a schedule
  // too large to hold.
  HorizonScheduleData(const TimeGp& gp, const HorizonGrid& grid, int horizon, const HorizonScheduleOptions& options);

  // A schedule computed before, from its parts, bit for bit; nothing is
  // recomputed. Throws SetupError on a grid or horizon the constructor
  // would refuse, an array whose size is not num_steps × values_per_step,
  // a non-finite value, a negative standard deviation, an unknown
  // covariance form or negative latent counts.
  static HorizonScheduleData restore(HorizonScheduleParts parts);

  // Schedules precomputed (by the constructor, not restore()) in this
  // process so far: what a caller that restores them can check.
  static std::uint64_t precomputed_count() noexcept;

  // All control steps of one array, read-only (to save the schedule).
  const std::vector<double>& array(ScheduleArray which) const noexcept;
  const HorizonScheduleOptions& options() const noexcept { return options_; }

  int horizon() const noexcept { return horizon_; }
  int num_steps() const noexcept { return grid_.num_steps; }
  const HorizonGrid& grid() const noexcept { return grid_; }
  HorizonCovariance covariance_form() const noexcept { return options_.covariance; }
  const ScheduleConditioning& conditioning() const noexcept { return conditioning_; }
  // Bytes held by the schedule.
  std::size_t memory_bytes() const noexcept;

  // Clamps a step index into [0, num_steps - 1].
  int clamp_step(int step) const noexcept {
    return step < 0 ? 0 : (step >= grid_.num_steps ? grid_.num_steps - 1 : step);
  }
  double step_time_s(int step) const noexcept { return grid_.start_s + step * grid_.period_s; }

  const double* position_mean(int step) const noexcept { return vector_at(position_mean_, step); }
  const double* velocity_mean(int step) const noexcept { return vector_at(velocity_mean_, step); }
  const double* position_std(int step) const noexcept { return vector_at(position_std_, step); }
  const double* velocity_std(int step) const noexcept { return vector_at(velocity_std_, step); }
  // Column-major N×N.
  const double* position_precision(int step) const noexcept { return matrix_at(position_precision_, step); }
  const double* velocity_precision(int step) const noexcept { return matrix_at(velocity_precision_, step); }

 private:
  HorizonScheduleData(const HorizonGrid& grid, int horizon, const HorizonScheduleOptions& options)
      : grid_(grid), horizon_(horizon), options_(options) {}

  const double* vector_at(const std::vector<double>& v, int step) const noexcept {
    return v.data() + static_cast<std::size_t>(clamp_step(step)) * horizon_;
  }
  const double* matrix_at(const std::vector<double>& m, int step) const noexcept {
    return m.data() + static_cast<std::size_t>(clamp_step(step)) * horizon_ * horizon_;
  }

  HorizonGrid grid_;
  int horizon_;
  HorizonScheduleOptions options_;
  ScheduleConditioning conditioning_;
  std::vector<double> position_mean_;       // num_steps × N
  std::vector<double> velocity_mean_;       // num_steps × N
  std::vector<double> position_std_;        // num_steps × N, of the inverted covariance
  std::vector<double> velocity_std_;        // num_steps × N
  std::vector<double> position_precision_;  // num_steps × N × N
  std::vector<double> velocity_precision_;  // num_steps × N × N
};

// What the controller reads for one step: views into the schedule, no copy.
template <int N>
struct HorizonWindow {
  using Vector = Eigen::Matrix<double, N, 1>;
  using Matrix = Eigen::Matrix<double, N, N>;
  double time_s;                                // t_k; the horizon is t_k + Δt … t_k + NΔt
  Eigen::Map<const Vector> position_mean;       // x̄ over the horizon
  Eigen::Map<const Vector> velocity_mean;       // ẋ̄ over the horizon
  Eigen::Map<const Vector> position_std;        // sqrt(diag Σ)
  Eigen::Map<const Vector> velocity_std;        // sqrt(diag Σ')
  Eigen::Map<const Matrix> position_precision;  // Σ⁻¹
  Eigen::Map<const Matrix> velocity_precision;  // Σ'⁻¹
};

template <int N>
class HorizonSchedule {
  static_assert(N >= 1 && N <= kMaxHorizon, "horizon must be in [1, kMaxHorizon]");

 public:
  HorizonSchedule(const TimeGp& gp, const HorizonGrid& grid, const HorizonScheduleOptions& options = {})
      : data_(gp, grid, N, options) {}
  // A schedule restored (HorizonScheduleData::restore); throws SetupError
  // when its horizon is not N.
  explicit HorizonSchedule(HorizonScheduleData data) : data_(std::move(data)) {
    if (data_.horizon() != N)
      throw_setup_error("GP horizon schedule", "a schedule of horizon ", data_.horizon(), " cannot serve horizon ", N);
  }

  // O(1), allocation-free; steps outside [0, num_steps) read the nearest end.
  HorizonWindow<N> window(int step) const noexcept {
    const int k = data_.clamp_step(step);
    return HorizonWindow<N>{data_.step_time_s(k),
                            Eigen::Map<const typename HorizonWindow<N>::Vector>(data_.position_mean(k)),
                            Eigen::Map<const typename HorizonWindow<N>::Vector>(data_.velocity_mean(k)),
                            Eigen::Map<const typename HorizonWindow<N>::Vector>(data_.position_std(k)),
                            Eigen::Map<const typename HorizonWindow<N>::Vector>(data_.velocity_std(k)),
                            Eigen::Map<const typename HorizonWindow<N>::Matrix>(data_.position_precision(k)),
                            Eigen::Map<const typename HorizonWindow<N>::Matrix>(data_.velocity_precision(k))};
  }

  const HorizonScheduleData& data() const noexcept { return data_; }
  int num_steps() const noexcept { return data_.num_steps(); }
  const ScheduleConditioning& conditioning() const noexcept { return data_.conditioning(); }

 private:
  HorizonScheduleData data_;
};

}  // namespace gpmpc::core
