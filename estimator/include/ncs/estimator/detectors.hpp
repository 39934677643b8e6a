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
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"
#include "ncs/estimator/observer.hpp"

namespace ncs {

/// Everything a detector may look at for one accepted sample.
struct MonitorSample {
  const Innovation* innovation = nullptr;  ///< r_k, S_k, z_k, p (always set by the estimator)
  /// h_k = C B e_{k−1}: the residual's response to the watermark excitation if the
  /// measurement ignored it (see WatermarkDetector); nullptr when there is no watermark.
  const Vector* watermark_response = nullptr;
  std::uint64_t k = 0;          ///< sample index
  std::int64_t arrival_ns = 0;  ///< when the sample reached the estimator [ns], any monotonic clock
  std::uint64_t missed_before = 0;  ///< samples lost between the previous accepted one and this
};

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::string name() const = 0;
  /// One accepted sample; returns true when the detector is in alarm at it.
  virtual bool update(const MonitorSample& sample) = 0;
  /// Time passes without a sample (now_ns in the clock of MonitorSample::arrival_ns);
  /// returns true when in alarm. Only the network detectors react.
  virtual bool on_tick(std::int64_t /*now_ns*/) { return false; }
  /// A sample was discarded as stale or duplicate.
  virtual void on_discarded() {}
  /// The transport rejected a frame that failed authentication.
  virtual void on_auth_failure() {}
  /// The transport's deadline QoS saw a sample period pass without a sample (DDS).
  virtual void on_deadline_missed() {}

  /// The monitored statistic after the last update (compared with threshold()).
  virtual double statistic() const = 0;
  virtual double threshold() const = 0;
  /// True when the alarm is statistic() < threshold() (the watermark test), not >.
  virtual bool alarms_below() const { return false; }
  /// True when the threshold comes from α (see the header comment); false for fixed limits.
  virtual bool alpha_calibrated() const { return true; }
  /// Alarms more than this many samples apart are independent under H0 (1: each sample's
  /// alarm is independent of the others; cusum/mewma alarms are a renewal process, also 1).
  virtual int alarm_memory() const { return 1; }
  /// Var(false-alarm count) / (n α (1 − α)) for long nominal runs: 1 for independent
  /// alarms (chi2; cusum and mewma, whose near-geometric run lengths make it ≈ 1), > 1
  /// for the windowed detectors whose alarms cluster. Widen a binomial interval by its
  /// square root (false_alarm_rate_interval()).
  virtual double alarm_dispersion() const { return 1.0; }
  virtual void reset() = 0;
  /// An independent copy with the same state: lets an attacker that knows the detector
  /// try a sample on the copy ("would this alarm?") without touching the original.
  virtual std::unique_ptr<Detector> clone() const = 0;
  /// Samples skipped because their residual could not be used (non-finite, or S_k not
  /// positive definite): counted, never silently folded into the statistic.
  std::uint64_t unusable() const { return unusable_; }

 protected:
  std::uint64_t unusable_ = 0;
};

/// Two-sided interval for a detector's false-alarm rate over n monitored samples at
/// `confidence` (normal approximation with the detector's alarm_dispersion()).
std::pair<double, double> false_alarm_rate_interval(const Detector& detector, std::uint64_t n,
                                                    double alpha, double confidence);
/// alarm_dispersion() of window_chi2: from the autocorrelation of the alarm indicator of a
/// long seeded run of i.i.d. χ²_p (computed once per (p, α, W) per process).
double window_chi2_dispersion(int dof, double alpha, int window);
/// alarm_dispersion() of the watermark test for a constant per-sample v: the window
/// statistics are Gaussian with correlation (W − j)/W at lag j, so the alarm indicators'
/// correlations follow from the bivariate normal orthant probability (numerical).
double watermark_dispersion(double alpha, int window);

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
  std::unique_ptr<Detector> clone() const override {
    return std::make_unique<CusumDetector>(*this);
  }
  /// bias b defaults to p + √(2p): one standard deviation of χ²_p above its mean.
  CusumDetector(int dof, double alpha, std::optional<double> bias = std::nullopt);
  std::string name() const override { return "cusum"; }
  bool update(const MonitorSample& s) override { return update(s.innovation->z); }
  bool update(double z);
  double statistic() const override { return stat_; }  ///< g_k before any restart
  double threshold() const override { return h_; }
  double bias() const { return b_; }
  void reset() override { g_ = stat_ = 0.0; }

 private:
  double b_, h_, g_ = 0.0, stat_ = 0.0;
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
  int window() const { return static_cast<int>(z_.size()); }
  int alarm_memory() const override { return window(); }
  double alarm_dispersion() const override { return dispersion_; }
  void reset() override;

 private:
  double dispersion_;
  std::vector<double> tau_;  // τ_n, n = 1..W
  std::vector<double> z_;    // ring buffer
  std::size_t next_ = 0, fill_ = 0;
  double sum_ = 0.0;
};

/// Result of the MEWMA threshold calibration (see mewma_calibration()).
struct MewmaCalibration {
  int dof = 0;
  double lambda = 0.0, alpha = 0.0;
  double threshold = 0.0;         ///< h: alarm when T²_k > h
  double arl = 0.0;               ///< in-control ARL at h estimated by the calibration runs
  double arl_std_error = 0.0;     ///< its Monte Carlo standard error
  int paths = 0;                  ///< independent in-control runs
  std::uint64_t path_length = 0;  ///< each run's length (censoring point), samples
  std::uint64_t seed = 0;
  std::string source;      ///< "computed", "memory" or "disk"
  std::string cache_file;  ///< the on-disk cache entry (empty: no cache directory)
  std::string cache_note;  ///< why the disk cache was not used, if it was not
};

/// h with in-control ARL 1/α for a MEWMA on i.i.d. N(0, I_p) vectors — which whitened
/// innovations are under H0 — by a seeded Monte Carlo of `paths` runs. Computed once per
/// (p, λ, α) per process and cached on disk (under $XDG_CACHE_HOME/ncs, else
/// ~/.cache/ncs) keyed by (p, λ, α) and the calibration version; a cache that cannot be
/// read or written only costs the computation (noted in cache_note).
const MewmaCalibration& mewma_calibration(int dof, double lambda, double alpha);
/// The cache entry in `file` if it holds a valid calibration for exactly (p, λ, α) and
/// this calibration version.
std::optional<MewmaCalibration> read_mewma_cache(const std::string& file, int dof, double lambda,
                                                 double alpha);
/// The same Monte Carlo without any cache (tests: another seed gives an independent check).
MewmaCalibration mewma_calibrate(int dof, double lambda, double alpha, std::uint64_t seed,
                                 int paths);
/// Monte Carlo in-control ARL of the MEWMA at threshold h (independent runs from `seed`).
double mewma_average_run_length(int dof, double lambda, double h, std::uint64_t seed, int paths,
                                double* std_error = nullptr);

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
  double statistic() const override { return t2_; }
  double threshold() const override { return cal_.threshold; }
  const MewmaCalibration& calibration() const { return cal_; }
  void reset() override;

 private:
  MewmaCalibration cal_;
  double lambda_;
  Vector m_, w_;
  double decay2_ = 1.0;  // (1 − λ)^{2k}
  double t2_ = 0.0;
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
  double statistic() const override { return t_; }
  double threshold() const override { return -z_alpha_; }
  bool alarms_below() const override { return true; }
  int alarm_memory() const override { return static_cast<int>(q_.size()); }
  double alarm_dispersion() const override { return dispersion_; }
  void reset() override;

 private:
  double z_alpha_, dispersion_;
  std::vector<double> q_, v_;  // ring buffers
  std::size_t next_ = 0;
  double sum_q_ = 0.0, sum_v_ = 0.0, t_ = 0.0;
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
  void reset() override { pending_ = stat_ = 0; }

 private:
  bool report() {
    stat_ = pending_;
    pending_ = 0;
    return stat_ > 0;
  }
  std::uint64_t pending_ = 0, stat_ = 0;
};

/// χ² quantile: τ with P(χ²_dof > τ) = alpha (Boost.Math).
double chi_square_threshold(int dof, double alpha);

/// Average run length of a one-sided CUSUM g⁺ = max(0, g + X − b), alarm when g > h,
/// for i.i.d. increments X with CDF `cdf`, starting at g = 0 (Brook–Evans, `states` cells).
double cusum_average_run_length(const std::function<double(double)>& cdf, double b, double h,
                                int states = 200);
/// h with in-control ARL = target for χ²_dof increments (bisection on the ARL).
double cusum_threshold_for_arl(int dof, double b, double target_arl);

/// Runs the configured detectors, by name from [monitor] detectors: chi2, cusum,
/// window_chi2, mewma, watermark, sequence, arrival, auth. alarms() has one flag per
/// detector, in that order, for the latest update or tick.
class ResidualMonitor {
 public:
  /// Ts: the sample period [s] (the arrival limit defaults to 5·Ts).
  ResidualMonitor(const MonitorConfig& config, int dof, double Ts);
  /// Residual detectors only, other settings at their defaults.
  ResidualMonitor(int dof, double alpha, const std::vector<std::string>& kinds,
                  std::optional<double> cusum_bias);
  /// One accepted sample (a lost sample feeds nothing). True when any detector alarms.
  bool update(const MonitorSample& sample);
  bool update(const Innovation& innovation);  ///< no watermark, no network information
  /// Time passes (now in the arrival clock): the network detectors check for silence.
  bool on_tick(std::int64_t now_ns);
  void on_discarded();
  void on_auth_failure();
  /// A transport deadline (DDS) passed without a sample: for the arrival detector.
  void on_deadline_missed();

  /// Copies carry every detector's state (an attacker's own copy of the monitor).
  ResidualMonitor(const ResidualMonitor& other);
  ResidualMonitor& operator=(const ResidualMonitor& other);
  ResidualMonitor(ResidualMonitor&&) = default;
  ResidualMonitor& operator=(ResidualMonitor&&) = default;

  const std::vector<std::unique_ptr<Detector>>& detectors() const { return detectors_; }
  const std::vector<bool>& alarms() const { return alarms_; }

 private:
  std::vector<std::unique_ptr<Detector>> detectors_;
  std::vector<bool> alarms_;
};

}  // namespace ncs
