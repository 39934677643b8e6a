// The plant process's logic: integrates the true (possibly nonlinear) dynamics, holds the
// applied input (zero-order hold, saturation) and samples noisy measurements.
#pragma once

#include <map>
#include <memory>

#include "ncs/core/random.hpp"
#include "ncs/core/scenario.hpp"

namespace ncs {

/// What the plant emits at each sample instant t_k = k·Ts.
struct Measurement {
  SampleHeader header;
  Vector y;          ///< measured output, absolute units of the model
  Vector u_applied;  ///< input applied over [t_{k−1}, t_k) (time average), absolute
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
  bool exact_;
  // Exact ZOH maps (Φ, Γ) per step length; the sample period is hit almost always.
  std::map<std::int64_t, std::pair<Matrix, Matrix>> zoh_cache_;
  Vector k1_, k2_, k3_, k4_, tmp_, w_, v_, next_;
  RandomStream process_rng_, measurement_rng_;
  GaussianNoise process_noise_, measurement_noise_;
  Measurement meas_;
};

}  // namespace ncs
