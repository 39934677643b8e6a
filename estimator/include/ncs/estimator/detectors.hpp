// Attack detectors of the residual monitor: residual tests on the innovation (r_k, S_k,
// z_k = r_kᵀ S_k⁻¹ r_k) with thresholds from a target false-alarm rate α, the watermark
// test, and network-level checks (sequence gaps, arrival gaps, authentication failures).
//
// What α means, per detector (the false-alarm tests check exactly this):
// - chi2, window_chi2, watermark: P(alarm at sample k | no attack) = α at every sample
//   (the marginal per-sample probability; exact: the statistic's null distribution is
//   known). chi2 alarms are independent Bernoulli(α); the windowed ones share samples, so
//   their alarms come in clusters (alarm_memory() samples long) and the alarm count has
//   the mean of a binomial but a larger variance.
// - cusum, mewma: the in-control average run length is 1/α and the statistic restarts
//   after an alarm, so alarms form a renewal process with long-run rate α.
// - sequence, arrival, auth: fixed limits from the scenario, not from α (their null
//   behaviour depends on the link, not on a residual distribution); alpha_calibrated()
//   is false and their false-alarm rate is only bounded, not matched.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ncs/estimator/calibration.hpp"
#include "ncs/estimator/detector.hpp"
#include "ncs/estimator/residual_monitor.hpp"

namespace ncs {

/// Alarm when z_k > τ with P(χ²_p > τ) = α.
class ChiSquareDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<ChiSquareDetector>(*this);
  }
  ChiSquareDetector(int dof, double alpha);
  std::string name() const override { return "chi2"; }
  bool update(const MonitorSample& s) override { return update(s.innovation->z); }
  bool update(double z);
  double statistic() const override { return statistic_; }
  double threshold() const override { return threshold_; }
  void reset() override { statistic_ = 0.0; }

 private:
  double threshold_, statistic_ = 0.0;
};

/// CUSUM on z_k: g_k = max(0, g_{k−1} + z_k − b), alarm when g_k > h, then g restarts at 0.
/// h is chosen so the in-control average run length is 1/α (Brook–Evans Markov chain on
/// the χ²_p increments), so alarms per sample match α like the χ² detector's.
class CusumDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<CusumDetector>(*this);
  }
  /// bias b defaults to p + √(2p): one standard deviation of χ²_p above its mean.
  CusumDetector(int dof, double alpha, std::optional<double> bias = std::nullopt);
  std::string name() const override { return "cusum"; }
  bool update(const MonitorSample& s) override { return update(s.innovation->z); }
  bool update(double z);
  double statistic() const override { return statistic_; }  ///< g_k before any restart
  double threshold() const override { return threshold_; }
  double bias() const { return bias_; }
  void reset() override { sum_ = statistic_ = 0.0; }

 private:
  double bias_, threshold_, sum_ = 0.0, statistic_ = 0.0;
};

/// Windowed χ²: Z_k = Σ z_j over the last W accepted samples, alarm when Z_k > τ_n with
/// P(χ²_{pn} > τ_n) = α, n = min(W, samples seen). Each z_j is χ²_p and independent of
/// the others under H0, also across losses (S_k is the one of its own sample), so every
/// sample's alarm probability is exactly α. Overlapping windows make consecutive alarms
/// dependent: the run length to the first alarm is longer than 1/α (the test is
/// conservative in that sense), and false alarms cluster over up to W samples.
class WindowChiSquareDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<WindowChiSquareDetector>(*this);
  }
  WindowChiSquareDetector(int dof, double alpha, int window);
  std::string name() const override { return "window_chi2"; }
  bool update(const MonitorSample& s) override { return update(s.innovation->z); }
  bool update(double z);
  double statistic() const override { return sum_; }
  double threshold() const override;  ///< τ_n for the current fill n (τ_W when full)
  int window() const { return static_cast<int>(recent_z_.size()); }
  int alarm_memory() const override { return window(); }
  double alarm_dispersion() const override { return dispersion_; }
  void reset() override;

 private:
  double dispersion_;
  std::vector<double> thresholds_;  // τ_n, n = 1..W
  std::vector<double> recent_z_;    // ring buffer
  std::size_t next_ = 0, fill_ = 0;
  double sum_ = 0.0;
};

/// Multivariate EWMA (Lowry et al.) on whitened residuals w_k = L_k⁻¹ r_k, S_k = L_k L_kᵀ:
/// m_k = λ w_k + (1 − λ) m_{k−1}, T²_k = m_kᵀ m_k / c_k with the exact variance
/// c_k = λ/(2−λ) (1 − (1−λ)^{2k}); alarm when T²_k > h (h from mewma_calibration()), then
/// m restarts at 0 so alarms form a renewal process at rate α.
class MewmaDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<MewmaDetector>(*this);
  }
  MewmaDetector(int dof, double alpha, double lambda);
  std::string name() const override { return "mewma"; }
  bool update(const MonitorSample& s) override;
  /// One whitened residual (N(0, I) under H0).
  bool update_whitened(const Vector& w);
  double statistic() const override { return statistic_; }
  double threshold() const override { return cal_.threshold; }
  const MewmaCalibration& calibration() const { return cal_; }
  void reset() override;

 private:
  MewmaCalibration cal_;
  double lambda_;
  Vector ewma_, whitened_;
  Eigen::LLT<Matrix> llt_;  // of S_k, reused so a sample allocates nothing
  double decay2_ = 1.0;     // (1 − λ)^{2k}
  double statistic_ = 0.0;
};

/// Physical watermarking (Mo & Sinopoli): the controller adds e_k ~ N(0, σ² I) to its
/// command for sample k and the estimator predicts with the input that includes it, so
/// nominal residuals are unchanged. Under replay the measurement no longer responds to
/// e_{k−1} while the prediction still does, so r_k = (terms independent of e_{k−1})
/// − h_k with h_k = C B e_{k−1} (the one-step response; later responses to e_{k−2}, …
/// pass through the filter and the feedback and are not used). With q_k = h_kᵀ S_k⁻¹ r_k
/// and v_k = h_kᵀ S_k⁻¹ h_k, the window statistic
///     T_k = Σ q_j / √(Σ v_j)  over the last W samples
/// is exactly N(0, 1) under H0 given the excitation (each r_j ~ N(0, S_j) independent of
/// e_{j−1} and of the other r), and has mean −√(Σ v_j) under replay. Alarm when
/// T_k < −Φ⁻¹(1 − α), so every sample's alarm probability is α; alarms cluster over W.
class WatermarkDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<WatermarkDetector>(*this);
  }
  WatermarkDetector(double alpha, int window);
  std::string name() const override { return "watermark"; }
  bool update(const MonitorSample& s) override;
  /// One sample's correlation q = hᵀ S⁻¹ r and its H0 variance v = hᵀ S⁻¹ h.
  bool update(double q, double v);
  double statistic() const override { return statistic_; }
  double threshold() const override { return -z_alpha_; }
  bool alarms_below() const override { return true; }
  int alarm_memory() const override { return static_cast<int>(correlations_.size()); }
  double alarm_dispersion() const override { return dispersion_; }
  void reset() override;

 private:
  double z_alpha_, dispersion_;
  std::vector<double> correlations_, variances_;  // ring buffers
  Eigen::LDLT<Matrix> ldlt_;  // of S_k, and S_k⁻¹ h_k: reused so a sample allocates nothing
  Vector Sinv_h_;
  std::size_t next_ = 0;
  double correlation_sum_ = 0.0, variance_sum_ = 0.0, statistic_ = 0.0;
};

/// A run of more than `max_missing` consecutive samples that were lost (gaps in k) or
/// arrived stale/duplicated. A gap is seen when the next sample arrives; stale samples
/// raise the alarm at the next update or tick.
class SequenceDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<SequenceDetector>(*this);
  }
  explicit SequenceDetector(int max_missing);
  std::string name() const override { return "sequence"; }
  bool update(const MonitorSample& s) override;
  bool on_tick(std::int64_t now_ns) override;
  void on_discarded() override;
  double statistic() const override { return static_cast<double>(stat_); }
  double threshold() const override { return max_missing_; }
  bool alpha_calibrated() const override { return false; }
  void reset() override { run_ = stat_ = 0, pending_ = false; }

 private:
  int max_missing_;
  std::uint64_t run_ = 0, stat_ = 0;
  bool pending_ = false;
};

/// Time between accepted samples above `max_interarrival_s`: checked at each arrival and,
/// while nothing arrives (a DoS), at every tick.
class ArrivalDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<ArrivalDetector>(*this);
  }
  explicit ArrivalDetector(double max_interarrival_s);
  std::string name() const override { return "arrival"; }
  bool update(const MonitorSample& s) override;
  bool on_tick(std::int64_t now_ns) override;
  /// A missed transport deadline is an alarm at the next sample or tick: the transport
  /// saw the silence before the detector's own clock did.
  void on_deadline_missed() override { deadline_missed_ = true; }
  double statistic() const override { return stat_s_; }  ///< the gap [s]
  double threshold() const override { return max_gap_s_; }
  bool alpha_calibrated() const override { return false; }
  void reset() override;

 private:
  double max_gap_s_;
  std::optional<std::int64_t> last_ns_;  // last arrival, or the first tick before any
  double stat_s_ = 0.0;
  bool deadline_missed_ = false;  // reported by the transport since the last decision
};

/// Any authentication failure since the previous report is an alarm (a genuine sender
/// never fails, so there is no false-alarm rate to calibrate).
class AuthFailureDetector final : public Detector {
 public:
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<AuthFailureDetector>(*this);
  }
  std::string name() const override { return "auth"; }
  bool update(const MonitorSample&) override { return report(); }
  bool on_tick(std::int64_t) override { return report(); }
  void on_auth_failure() override { ++pending_; }
  double statistic() const override { return static_cast<double>(stat_); }
  double threshold() const override { return 0.0; }
  bool alpha_calibrated() const override { return false; }
  bool alarms_only_under_attack() const override { return true; }
  void reset() override { pending_ = stat_ = 0; }

 private:
  bool report() {
    stat_ = pending_;
    pending_ = 0;
    return stat_ > 0;
  }
  std::uint64_t pending_ = 0, stat_ = 0;
};

}  // namespace ncs
