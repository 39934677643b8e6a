// Offline calibration of the detectors: thresholds from a target false-alarm rate where
// no closed form exists (the CUSUM Brook–Evans chain, the MEWMA Monte Carlo and its disk
// cache) and the alarm dispersions of the windowed tests. Each result is a pure function
// of its arguments, computed once per process.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace ncs {

/// χ² quantile: τ with P(χ²_dof > τ) = alpha (Boost.Math).
double chi_square_threshold(int dof, double alpha);

/// Average run length of a one-sided CUSUM g⁺ = max(0, g + X − b), alarm when g > h,
/// for i.i.d. increments X with CDF `cdf`, starting at g = 0 (Brook–Evans, `states` cells).
double cusum_average_run_length(const std::function<double(double)>& cdf, double b, double h,
                                int states = 200);
/// h with in-control ARL = target for χ²_dof increments: ARL(h) ≥ target, and below it
/// by 1e-5 · h the ARL is short of target (regula falsi on log ARL).
double cusum_threshold_for_arl(int dof, double b, double target_arl);

/// alarm_dispersion() of window_chi2: from the autocorrelation of the alarm indicator of a
/// long seeded run of i.i.d. χ²_p (computed once per (p, α, W) per process).
double window_chi2_dispersion(int dof, double alpha, int window);
/// alarm_dispersion() of the watermark test for a constant per-sample v: the window
/// statistics are Gaussian with correlation (W − j)/W at lag j, so the alarm indicators'
/// correlations follow from the bivariate normal orthant probability (numerical).
double watermark_dispersion(double alpha, int window);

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
/// (p, λ, α) per process and cached on disk as one JSON file per key (under
/// $XDG_CACHE_HOME/ncs, else ~/.cache/ncs) keyed by (p, λ, α) and the calibration version;
/// a cache that cannot be read or written only costs the computation (noted in cache_note).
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

}  // namespace ncs
