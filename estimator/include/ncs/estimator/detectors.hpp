// Residual-based detectors on z_k = r_kᵀ S_k⁻¹ r_k, with thresholds from a target
// false-alarm rate α, and the residual monitor that runs them.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ncs/estimator/observer.hpp"

namespace ncs {

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::string name() const = 0;
  /// Feeds one residual statistic; returns true when the detector is in alarm.
  virtual bool update(double z) = 0;
  /// The monitored statistic after the last update (compared with threshold()).
  virtual double statistic() const = 0;
  virtual double threshold() const = 0;
  virtual void reset() = 0;
};

/// Alarm when z_k > τ with P(χ²_p > τ) = α.
class ChiSquareDetector final : public Detector {
 public:
  ChiSquareDetector(int dof, double alpha);
  std::string name() const override { return "chi2"; }
  bool update(double z) override;
  double statistic() const override { return z_; }
  double threshold() const override { return tau_; }
  void reset() override { z_ = 0.0; }

 private:
  double tau_, z_ = 0.0;
};

/// CUSUM on z_k: g_k = max(0, g_{k−1} + z_k − b), alarm when g_k > h, then g restarts at 0.
/// h is chosen so the in-control average run length is 1/α (Brook–Evans Markov chain on
/// the χ²_p increments), so alarms per sample match α like the χ² detector's.
class CusumDetector final : public Detector {
 public:
  /// bias b defaults to p + √(2p): one standard deviation of χ²_p above its mean.
  CusumDetector(int dof, double alpha, std::optional<double> bias = std::nullopt);
  std::string name() const override { return "cusum"; }
  bool update(double z) override;
  double statistic() const override { return stat_; }  ///< g_k before any restart
  double threshold() const override { return h_; }
  double bias() const { return b_; }
  void reset() override { g_ = stat_ = 0.0; }

 private:
  double b_, h_, g_ = 0.0, stat_ = 0.0;
};

/// χ² quantile: τ with P(χ²_dof > τ) = alpha (Boost.Math).
double chi_square_threshold(int dof, double alpha);

/// Average run length of a one-sided CUSUM g⁺ = max(0, g + X − b), alarm when g > h,
/// for i.i.d. increments X with CDF `cdf`, starting at g = 0 (Brook–Evans, `states` cells).
double cusum_average_run_length(const std::function<double(double)>& cdf, double b, double h,
                                int states = 200);
/// h with in-control ARL = target for χ²_dof increments (bisection on the ARL).
double cusum_threshold_for_arl(int dof, double b, double target_arl);

/// Runs the configured detectors on every innovation; a missing sample feeds nothing.
class ResidualMonitor {
 public:
  ResidualMonitor(int dof, double alpha, const std::vector<std::string>& kinds,
                  std::optional<double> cusum_bias);
  /// Returns true when any detector is in alarm at this sample.
  bool update(const Innovation& innovation);
  const std::vector<std::unique_ptr<Detector>>& detectors() const { return detectors_; }
  const std::vector<bool>& alarms() const { return alarms_; }

 private:
  std::vector<std::unique_ptr<Detector>> detectors_;
  std::vector<bool> alarms_;
};

}  // namespace ncs
