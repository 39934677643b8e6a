// The plant process's logic: integrates the true (possibly nonlinear) dynamics, holds the
// applied input (zero-order hold, saturation) and samples noisy measurements.
#pragma once

#include <map>
#include <memory>
#include <optional>

#include "ncs/core/random.hpp"
#include "ncs/core/scenario.hpp"

namespace ncs {

/// What the plant emits at each sample instant t_k = k·Ts.
struct Measurement {
  SampleHeader header;
  Vector y;          ///< measured output, absolute units of the model
  Vector u_applied;  ///< input applied over [t_{k−1}, t_k) (time average), absolute
  /// The inputs that acted over [t_{k−1}, t_k): u_start from t_{k−1}, u_end up to t_k
  /// (what the sensor sample reports), switched at switch_ns [ns plant time], the last
  /// instant in the period an input was applied (t_{k−1} when none was). Absolute.
  Vector u_start, u_end;
  std::int64_t switch_ns = 0;
};

struct PlantCounters {
  std::uint64_t applied = 0;     ///< commands applied
  std::uint64_t stale = 0;       ///< commands answering an older sample than one applied
  std::uint64_t malformed = 0;   ///< commands of the wrong size
  std::uint64_t safe_input = 0;  ///< times the actuation timeout switched to safe_u
};

class PlantSimulator {
 public:
  /// Time is in integer nanoseconds so that sample instants are exact.
  PlantSimulator(std::shared_ptr<const PlantModel> model, const PlantConfig& config,
                 std::uint64_t seed);

  /// Integrates the true state up to t_ns holding the current input (RK4 sub-steps, or
  /// the exact ZOH solution for linear models). t_ns must not go backwards.
  void advance_to(std::int64_t t_ns);

  /// Applies an input from now on (absolute units), clipped to [u_min, u_max].
  /// Returns true when it had to clip.
  bool apply(const Vector& u);

  /// Applies the command computed from sample k, unless a command for the same or a newer
  /// sample was already applied (reordered or duplicated delivery): counted and dropped.
  bool apply_command(std::uint64_t k, const Vector& u);
  const PlantCounters& counters() const { return counters_; }

  /// Samples y_k at the next sample instant; the caller must have advanced to it.
  /// Adds the process noise w_{k−1} for the interval just finished.
  const Measurement& sample();

  std::int64_t time_ns() const { return t_ns_; }
  std::int64_t period_ns() const { return period_ns_; }
  const Vector& state() const { return x_; }
  const Vector& applied_input() const { return u_; }

 private:
  void step_exact(double dt);
  void step_rk4(double dt);

  std::shared_ptr<const PlantModel> model_;
  PlantConfig cfg_;
  OperatingPoint op_;
  std::int64_t period_ns_;
  std::int64_t t_ns_ = 0;
  std::int64_t interval_start_ns_ = 0;
  std::uint64_t k_ = 0;
  Vector x_, u_, u_integral_;
  bool saturated_ = false;
  bool safe_ = false;  ///< holding safe_u after an actuation timeout
  std::int64_t last_command_ns_ = 0;
  std::int64_t last_apply_ns_ = 0;  ///< when apply() last ran (an input switch)
  Vector u_at_interval_start_;
  std::optional<std::uint64_t> last_command_k_;
  PlantCounters counters_;
  bool exact_;
  // Exact ZOH maps (Φ, Γ) per step length; the sample period is hit almost always.
  std::map<std::int64_t, std::pair<Matrix, Matrix>> zoh_cache_;
  Vector k1_, k2_, k3_, k4_, tmp_, w_, v_, next_, du_;
  RandomStream process_rng_, measurement_rng_;
  GaussianNoise process_noise_, measurement_noise_;
  Measurement meas_;
};

}  // namespace ncs
