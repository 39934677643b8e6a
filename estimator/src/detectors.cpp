#include "ncs/estimator/detectors.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/random/normal_distribution.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "ncs/core/splitmix.hpp"

namespace ncs {

double chi_square_threshold(int dof, double alpha) {
  if (dof < 1) throw std::invalid_argument("chi-square detector: dof must be >= 1");
  if (!(alpha > 0.0 && alpha < 1.0)) throw std::invalid_argument("alpha must be in (0, 1)");
  return boost::math::quantile(boost::math::complement(boost::math::chi_squared(dof), alpha));
}

ChiSquareDetector::ChiSquareDetector(int dof, double alpha)
    : tau_(chi_square_threshold(dof, alpha)) {}

bool ChiSquareDetector::update(double z) {
  if (!std::isfinite(z)) {
    ++unusable_;
    return false;
  }
  z_ = z;
  return z_ > tau_;
}

double cusum_average_run_length(const std::function<double(double)>& cdf, double b, double h,
                                int states) {
  // State 0 is the atom g = 0; states 1..N are cells ((j−1)w, jw] of [0, h] represented
  // by their midpoints. ARL from g = 0 is the first entry of (I − R)⁻¹ 1.
  const int N = states;
  const double w = h / N;
  // From a midpoint (i − ½)w the edges of cell j sit at b + (j − i + ½)w: the chain only
  // needs the CDF at 2N + 1 points, F_edge[d] = F(b + (d − N + ½) w).
  std::vector<double> edge(static_cast<std::size_t>(2 * N + 1));
  for (int d = 0; d <= 2 * N; ++d) edge[static_cast<std::size_t>(d)] = cdf(b + (d - N + 0.5) * w);
  auto F = [&](int i, int j) {  // F(b − g_i + j w) for i ≥ 1
    return edge[static_cast<std::size_t>(j - i + N)];
  };
  Matrix IR = Matrix::Identity(N + 1, N + 1);
  for (int i = 0; i <= N; ++i) {
    double prev = i == 0 ? cdf(b) : F(i, 0);
    IR(i, 0) -= prev;
    for (int j = 1; j <= N; ++j) {
      const double cur = i == 0 ? cdf(b + j * w) : F(i, j);
      IR(i, j) -= cur - prev;
      prev = cur;
    }
  }
  const Vector arl = IR.partialPivLu().solve(Vector::Ones(N + 1));
  return arl(0);
}

double cusum_threshold_for_arl(int dof, double b, double target_arl) {
  // Thresholds are a pure function of (dof, b, ARL) and cost a few hundred LU solves:
  // compute each once per process.
  static std::mutex mu;
  static std::map<std::tuple<int, double, double>, double> cache;
  const std::lock_guard lock(mu);
  const auto key = std::make_tuple(dof, b, target_arl);
  if (auto it = cache.find(key); it != cache.end()) return it->second;

  const boost::math::chi_squared chi(dof);
  auto cdf = [&](double x) { return x <= 0.0 ? 0.0 : boost::math::cdf(chi, x); };
  double lo = 0.0, hi = 1.0;
  while (cusum_average_run_length(cdf, b, hi) < target_arl) {
    lo = hi;
    hi *= 2.0;
    if (hi > 1e6) throw std::runtime_error("cusum: no threshold reaches the target run length");
  }
  for (int it = 0; it < 60 && hi - lo > 1e-5 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (cusum_average_run_length(cdf, b, mid) < target_arl ? lo : hi) = mid;
  }
  cache.emplace(key, hi);
  return hi;
}

CusumDetector::CusumDetector(int dof, double alpha, std::optional<double> bias)
    : b_(bias.value_or(dof + std::sqrt(2.0 * dof))) {
  if (!(b_ > dof)) {
    throw std::invalid_argument(fmt::format(
        "cusum: bias {} must exceed the residual's mean {} or the statistic drifts up", b_, dof));
  }
  h_ = cusum_threshold_for_arl(dof, b_, 1.0 / alpha);
}

bool CusumDetector::update(double z) {
  if (!std::isfinite(z)) {
    ++unusable_;
    return false;
  }
  g_ = std::max(0.0, g_ + z - b_);
  stat_ = g_;
  if (g_ > h_) {
    g_ = 0.0;  // restart, so alarms form a renewal process at rate ≈ α
    return true;
  }
  return false;
}

// ---------------------------------------------------------------- windowed χ²

double window_chi2_dispersion(int dof, double alpha, int window) {
  if (window <= 1) return 1.0;
  static std::mutex mu;
  static std::map<std::tuple<int, double, int>, double> cache;
  const std::lock_guard lock(mu);
  const auto key = std::make_tuple(dof, alpha, window);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  // D = 1 + 2 Σ_{j<W} ρ_j from one long run; ρ_j beyond W − 1 are exactly 0. With 10⁶
  // samples the standard error of D is about 2√W/1000, far below what a test resolves.
  constexpr std::size_t kSamples = 1000000;
  const double tau = chi_square_threshold(dof * window, alpha);
  std::mt19937_64 rng(0x77696e646f77);
  boost::random::normal_distribution<double> normal;
  std::vector<double> z(kSamples);
  for (auto& v : z) {
    v = 0.0;
    for (int j = 0; j < dof; ++j) {
      const double x = normal(rng);
      v += x * x;
    }
  }
  std::vector<char> alarm(kSamples, 0);
  double sum = 0.0;
  const auto W = static_cast<std::size_t>(window);
  for (std::size_t k = 0; k < kSamples; ++k) {
    sum += z[k];
    if (k >= W) sum -= z[k - W];
    if (k + 1 >= W) alarm[k] = sum > tau;
  }
  const std::size_t first = W - 1, n = kSamples - first;
  double mean = 0.0;
  for (std::size_t k = first; k < kSamples; ++k) mean += alarm[k];
  mean /= static_cast<double>(n);
  const double var = mean * (1.0 - mean);
  double D = 1.0;
  for (std::size_t lag = 1; lag < W; ++lag) {
    double c = 0.0;
    for (std::size_t k = first; k + lag < kSamples; ++k) c += alarm[k] * alarm[k + lag];
    c = c / static_cast<double>(n - lag) - mean * mean;
    D += 2.0 * c / var;
  }
  cache.emplace(key, D);
  return D;
}

double watermark_dispersion(double alpha, int window) {
  if (window <= 1) return 1.0;
  const double h = -boost::math::quantile(boost::math::complement(boost::math::normal(), alpha));
  // P(T_k < h, T_{k+j} < h) = Φ(h)² + (1/2π) ∫_0^{asin ρ} exp(−h²/(1 + sin θ)) dθ
  // (Sheppard), integrated by Simpson's rule on a smooth integrand.
  auto orthant = [&](double rho) {
    const int N = 400;
    const double top = std::asin(rho), step = top / N;
    double acc = 0.0;
    for (int i = 0; i <= N; ++i) {
      const double f = std::exp(-h * h / (1.0 + std::sin(i * step)));
      acc += f * (i == 0 || i == N ? 1.0 : (i % 2 ? 4.0 : 2.0));
    }
    return alpha * alpha + acc * step / 3.0 / (2.0 * std::numbers::pi);
  };
  double D = 1.0;
  for (int j = 1; j < window; ++j) {
    const double rho = static_cast<double>(window - j) / window;
    D += 2.0 * (orthant(rho) - alpha * alpha) / (alpha * (1.0 - alpha));
  }
  return D;
}

std::pair<double, double> false_alarm_rate_interval(const Detector& d, std::uint64_t n,
                                                    double alpha, double confidence) {
  if (n == 0) return {0.0, 1.0};
  const double z =
      boost::math::quantile(boost::math::complement(boost::math::normal(), (1 - confidence) / 2));
  const double half =
      z * std::sqrt(alpha * (1.0 - alpha) * d.alarm_dispersion() / static_cast<double>(n));
  return {std::max(0.0, alpha - half), std::min(1.0, alpha + half)};
}

WindowChiSquareDetector::WindowChiSquareDetector(int dof, double alpha, int window)
    : dispersion_(window_chi2_dispersion(dof, alpha, window)) {
  if (window < 1) throw std::invalid_argument("window_chi2: window must be >= 1");
  tau_.reserve(static_cast<std::size_t>(window));
  for (int n = 1; n <= window; ++n) tau_.push_back(chi_square_threshold(dof * n, alpha));
  z_.assign(static_cast<std::size_t>(window), 0.0);
}

double WindowChiSquareDetector::threshold() const {
  return tau_[fill_ == 0 ? tau_.size() - 1 : fill_ - 1];
}

bool WindowChiSquareDetector::update(double z) {
  if (!std::isfinite(z)) {
    ++unusable_;
    return false;
  }
  if (fill_ == z_.size())
    sum_ -= z_[next_];
  else
    ++fill_;
  z_[next_] = z;
  sum_ += z;
  next_ = (next_ + 1) % z_.size();
  // Running sums drift by rounding; re-add the window once per lap to stay exact.
  if (next_ == 0) {
    sum_ = 0.0;
    for (double v : z_) sum_ += v;
  }
  return sum_ > threshold();
}

void WindowChiSquareDetector::reset() {
  std::fill(z_.begin(), z_.end(), 0.0);
  next_ = fill_ = 0;
  sum_ = 0.0;
}

// ---------------------------------------------------------------- MEWMA

namespace {

// Bump when the calibration procedure changes: old disk entries are then ignored.
constexpr int kMewmaCalibrationVersion = 1;
constexpr int kMewmaPaths = 8000;                   // ARL relative standard error ≈ 1/√paths
constexpr std::uint64_t kMewmaSeed = 0x6d65776d61;  // fixed: every process gets the same h
constexpr double kMewmaLengthInArls = 8.0;          // censoring at 8 ARL biases it by ~e⁻⁸

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t path) {
  return mix64(seed ^ (path * kGoldenGamma));
}

// The running maxima of one in-control T² path: (k, T²_k) each time T² sets a new record.
// The run length at threshold h is the k of the first record above h, so one set of paths
// gives the ARL at every h.
struct Records {
  std::vector<std::uint32_t> k;
  std::vector<double> value;
};

std::vector<Records> mewma_paths(int dof, double lambda, std::uint64_t length, std::uint64_t seed,
                                 int paths) {
  std::vector<Records> out(static_cast<std::size_t>(paths));
  Vector m(dof);
  boost::random::normal_distribution<double> normal;
  const double a = 1.0 - lambda, a2 = a * a, c_inf = lambda / (2.0 - lambda);
  for (int i = 0; i < paths; ++i) {
    std::mt19937_64 rng(mix_seed(seed, static_cast<std::uint64_t>(i)));
    m.setZero();
    double decay2 = 1.0, best = -1.0;
    auto& rec = out[static_cast<std::size_t>(i)];
    for (std::uint64_t k = 1; k <= length; ++k) {
      double t2 = 0.0;
      decay2 *= a2;
      for (int j = 0; j < dof; ++j) {
        m(j) = lambda * normal(rng) + a * m(j);
        t2 += m(j) * m(j);
      }
      t2 /= c_inf * (1.0 - decay2);
      if (t2 > best) {
        best = t2;
        rec.k.push_back(static_cast<std::uint32_t>(k));
        rec.value.push_back(t2);
      }
    }
  }
  return out;
}

// Mean and standard error of the run length at h over the recorded paths.
std::pair<double, double> arl_at(const std::vector<Records>& paths, double h,
                                 std::uint64_t length) {
  double sum = 0.0, sum2 = 0.0;
  for (const auto& r : paths) {
    const auto it = std::upper_bound(r.value.begin(), r.value.end(), h);
    const double rl =
        it == r.value.end()
            ? static_cast<double>(length)  // censored: no alarm in the run
            : static_cast<double>(r.k[static_cast<std::size_t>(it - r.value.begin())]);
    sum += rl;
    sum2 += rl * rl;
  }
  const double n = static_cast<double>(paths.size());
  const double mean = sum / n;
  const double var = std::max(0.0, sum2 / n - mean * mean);
  return {mean, std::sqrt(var / n)};
}

void check_mewma_args(int dof, double lambda, double alpha) {
  if (dof < 1) throw std::invalid_argument("mewma: dof must be >= 1");
  if (!(lambda > 0.0 && lambda <= 1.0))
    throw std::invalid_argument("mewma: lambda must be in (0, 1]");
  if (!(alpha > 0.0 && alpha < 0.5))
    throw std::invalid_argument("mewma: alpha must be in (0, 0.5)");
}

std::string cache_directory() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && x[0] == '/')
    return std::string(x) + "/ncs";
  if (const char* home = std::getenv("HOME"); home && home[0] == '/')
    return std::string(home) + "/.cache/ncs";
  return "";
}

std::string cache_line(const MewmaCalibration& c) {
  return fmt::format(
      "ncs-mewma-calibration v={} p={} lambda={:a} alpha={:a} h={:a} arl={:a} se={:a} "
      "paths={} length={} seed={}\n",
      kMewmaCalibrationVersion, c.dof, c.lambda, c.alpha, c.threshold, c.arl, c.arl_std_error,
      c.paths, c.path_length, c.seed);
}

// Parses a cache entry; nullopt when it is not one for exactly (p, λ, α, version).
std::optional<MewmaCalibration> parse_cache_line(const std::string& line, int dof, double lambda,
                                                 double alpha) {
  std::istringstream in(line);
  std::string tag;
  if (!(in >> tag) || tag != "ncs-mewma-calibration") return std::nullopt;
  std::map<std::string, std::string> kv;
  for (std::string tok; in >> tok;) {
    const auto eq = tok.find('=');
    if (eq == std::string::npos) return std::nullopt;
    kv[tok.substr(0, eq)] = tok.substr(eq + 1);
  }
  for (const char* key : {"v", "p", "lambda", "alpha", "h", "arl", "se", "paths", "length", "seed"})
    if (!kv.count(key)) return std::nullopt;
  auto num = [&](const char* key, double& out) {
    const std::string& s = kv[key];
    char* end = nullptr;
    out = std::strtod(s.c_str(), &end);
    return end && *end == '\0' && !s.empty() && std::isfinite(out);
  };
  MewmaCalibration c;
  double v = 0, p = 0, l = 0, a = 0, paths = 0, length = 0, seed = 0;
  if (!num("v", v) || !num("p", p) || !num("lambda", l) || !num("alpha", a) ||
      !num("h", c.threshold) || !num("arl", c.arl) || !num("se", c.arl_std_error) ||
      !num("paths", paths) || !num("length", length) || !num("seed", seed))
    return std::nullopt;
  if (v != kMewmaCalibrationVersion || p != dof || l != lambda || a != alpha) return std::nullopt;
  if (!(c.threshold > 0.0)) return std::nullopt;
  c.dof = dof;
  c.lambda = lambda;
  c.alpha = alpha;
  c.paths = static_cast<int>(paths);
  c.path_length = static_cast<std::uint64_t>(length);
  c.seed = std::stoull(kv["seed"]);
  return c;
}

// Stores the entry atomically (temporary file, then rename) so concurrent processes
// calibrating the same key never see a torn file. Returns "" or what went wrong.
std::string store_cache(const std::string& file, const MewmaCalibration& c) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(file).parent_path(), ec);
  if (ec)
    return fmt::format("cannot create {}: {}", fs::path(file).parent_path().string(), ec.message());
  const std::string tmp = fmt::format("{}.tmp.{}", file, ::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << cache_line(c);
    out.flush();
    if (!out) {
      fs::remove(tmp, ec);
      return fmt::format("cannot write {}", tmp);
    }
  }
  fs::rename(tmp, file, ec);
  if (ec) {
    const std::string why = fmt::format("cannot rename {} to {}: {}", tmp, file, ec.message());
    fs::remove(tmp, ec);
    return why;
  }
  return "";
}

}  // namespace

std::optional<MewmaCalibration> read_mewma_cache(const std::string& file, int dof, double lambda,
                                                 double alpha) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line)) return std::nullopt;
  return parse_cache_line(line, dof, lambda, alpha);
}

double mewma_average_run_length(int dof, double lambda, double h, std::uint64_t seed, int paths,
                                double* std_error) {
  // Runs long enough that censoring is negligible for any h whose ARL is below ~1e6.
  std::uint64_t length = 1000;
  for (;;) {
    const auto recs = mewma_paths(dof, lambda, length, seed, paths);
    const auto [arl, se] = arl_at(recs, h, length);
    if (arl * kMewmaLengthInArls <= static_cast<double>(length) || length > (1ull << 24)) {
      if (std_error) *std_error = se;
      return arl;
    }
    length *= 4;
  }
}

MewmaCalibration mewma_calibrate(int dof, double lambda, double alpha, std::uint64_t seed,
                                 int paths) {
  check_mewma_args(dof, lambda, alpha);
  if (paths < 100) throw std::invalid_argument("mewma: calibration needs >= 100 paths");
  MewmaCalibration c;
  c.dof = dof;
  c.lambda = lambda;
  c.alpha = alpha;
  c.paths = paths;
  c.seed = seed;
  c.path_length = static_cast<std::uint64_t>(std::ceil(kMewmaLengthInArls / alpha));
  const auto recs = mewma_paths(dof, lambda, c.path_length, seed, paths);
  const double target = 1.0 / alpha;
  // ARL(h) is non-decreasing in h; bisect between h = 0 (alarm at once) and the largest
  // value any path reached (no alarm at all: ARL = the censoring length).
  double lo = 0.0, hi = 0.0;
  for (const auto& r : recs) hi = std::max(hi, r.value.back());
  if (arl_at(recs, hi, c.path_length).first < target)
    throw std::runtime_error("mewma: calibration runs too short for the target run length");
  for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (arl_at(recs, mid, c.path_length).first < target ? lo : hi) = mid;
  }
  c.threshold = hi;
  std::tie(c.arl, c.arl_std_error) = arl_at(recs, hi, c.path_length);
  c.source = "computed";
  return c;
}

const MewmaCalibration& mewma_calibration(int dof, double lambda, double alpha) {
  check_mewma_args(dof, lambda, alpha);
  static std::mutex mu;
  static std::map<std::tuple<int, double, double>, MewmaCalibration> memory;
  const std::lock_guard lock(mu);
  const auto key = std::make_tuple(dof, lambda, alpha);
  if (auto it = memory.find(key); it != memory.end()) return it->second;

  MewmaCalibration c;
  std::string note;
  const std::string dir = cache_directory();
  const std::string file = dir.empty()
                               ? ""
                               : fmt::format("{}/mewma-v{}-p{}-lambda{:a}-alpha{:a}.txt", dir,
                                             kMewmaCalibrationVersion, dof, lambda, alpha);
  bool loaded = false;
  if (file.empty()) {
    note = "no cache directory (neither XDG_CACHE_HOME nor HOME is set)";
  } else if (std::filesystem::exists(file)) {
    if (auto parsed = read_mewma_cache(file, dof, lambda, alpha)) {
      c = *parsed;
      c.source = "disk";
      loaded = true;
    } else {
      note = "ignored an unreadable cache entry; recomputed";
    }
  }
  if (!loaded) {
    c = mewma_calibrate(dof, lambda, alpha, kMewmaSeed, kMewmaPaths);
    if (!file.empty()) {
      const std::string why = store_cache(file, c);
      if (!why.empty()) note = note.empty() ? why : note + "; " + why;
    }
  }
  c.cache_file = file;
  c.cache_note = note;
  // Later lookups in this process return this entry, which says where it came from.
  return memory.emplace(key, c).first->second;
}

MewmaDetector::MewmaDetector(int dof, double alpha, double lambda)
    : cal_(mewma_calibration(dof, lambda, alpha)), lambda_(lambda), m_(Vector::Zero(dof)) {}

bool MewmaDetector::update(const MonitorSample& s) {
  const Innovation& in = *s.innovation;
  // Any square root of S_k whitens; the Cholesky factor is the cheapest.
  const Eigen::LLT<Matrix> llt(in.S);
  if (llt.info() != Eigen::Success) {
    ++unusable_;
    return false;
  }
  w_ = llt.matrixL().solve(in.r);
  if (!w_.allFinite()) {
    ++unusable_;
    return false;
  }
  return update_whitened(w_);
}

bool MewmaDetector::update_whitened(const Vector& w) {
  const double a = 1.0 - lambda_;
  m_ = lambda_ * w + a * m_;
  decay2_ *= a * a;
  t2_ = m_.squaredNorm() / (lambda_ / (2.0 - lambda_) * (1.0 - decay2_));
  if (t2_ > cal_.threshold) {
    m_.setZero();  // restart, so alarms form a renewal process at rate ≈ α
    decay2_ = 1.0;
    return true;
  }
  return false;
}

void MewmaDetector::reset() {
  m_.setZero();
  decay2_ = 1.0;
  t2_ = 0.0;
}

// ---------------------------------------------------------------- watermark

WatermarkDetector::WatermarkDetector(double alpha, int window)
    : z_alpha_(boost::math::quantile(boost::math::complement(boost::math::normal(), alpha))),
      dispersion_(watermark_dispersion(alpha, window)) {
  if (window < 1) throw std::invalid_argument("watermark: window must be >= 1");
  q_.assign(static_cast<std::size_t>(window), 0.0);
  v_.assign(static_cast<std::size_t>(window), 0.0);
}

bool WatermarkDetector::update(const MonitorSample& s) {
  if (!s.watermark_response) return false;  // no excitation known for this sample
  const Innovation& in = *s.innovation;
  const Eigen::LDLT<Matrix> ldlt(in.S);
  const Vector Sinv_h = ldlt.solve(*s.watermark_response);
  const double q = Sinv_h.dot(in.r), v = Sinv_h.dot(*s.watermark_response);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || !std::isfinite(q) ||
      !std::isfinite(v) || v < 0.0) {
    ++unusable_;
    return false;
  }
  return update(q, v);
}

bool WatermarkDetector::update(double q, double v) {
  sum_q_ += q - q_[next_];
  sum_v_ += v - v_[next_];
  q_[next_] = q;
  v_[next_] = v;
  next_ = (next_ + 1) % q_.size();
  if (next_ == 0) {  // re-add once per lap: running sums drift by rounding
    sum_q_ = sum_v_ = 0.0;
    for (std::size_t i = 0; i < q_.size(); ++i) sum_q_ += q_[i], sum_v_ += v_[i];
  }
  t_ = sum_v_ > 0.0 ? sum_q_ / std::sqrt(sum_v_) : 0.0;
  return t_ < -z_alpha_;
}

void WatermarkDetector::reset() {
  std::fill(q_.begin(), q_.end(), 0.0);
  std::fill(v_.begin(), v_.end(), 0.0);
  next_ = 0;
  sum_q_ = sum_v_ = t_ = 0.0;
}

// ---------------------------------------------------------------- network level

SequenceDetector::SequenceDetector(int max_missing) : max_missing_(max_missing) {
  if (max_missing < 0) throw std::invalid_argument("sequence: max_missing must be >= 0");
}

bool SequenceDetector::update(const MonitorSample& s) {
  run_ += s.missed_before;
  stat_ = run_;
  const bool alarm = pending_ || run_ > static_cast<std::uint64_t>(max_missing_);
  run_ = 0;  // an in-order sample ends the run
  pending_ = false;
  return alarm;
}

bool SequenceDetector::on_tick(std::int64_t) {
  const bool alarm = pending_;
  pending_ = false;
  stat_ = run_;
  return alarm;
}

void SequenceDetector::on_discarded() {
  ++run_;
  if (run_ > static_cast<std::uint64_t>(max_missing_)) pending_ = true;
}

ArrivalDetector::ArrivalDetector(double max_interarrival_s) : max_gap_s_(max_interarrival_s) {
  if (!(max_interarrival_s > 0.0))
    throw std::invalid_argument("arrival: max_interarrival_s must be > 0");
}

bool ArrivalDetector::update(const MonitorSample& s) {
  const bool had = last_ns_.has_value();
  stat_s_ = had ? static_cast<double>(s.arrival_ns - *last_ns_) * 1e-9 : 0.0;
  last_ns_ = s.arrival_ns;
  return (had && stat_s_ > max_gap_s_) || std::exchange(deadline_missed_, false);
}

bool ArrivalDetector::on_tick(std::int64_t now_ns) {
  if (!last_ns_) {
    last_ns_ = now_ns;  // nothing arrived yet: silence counts from the first tick
    stat_s_ = 0.0;
    return false;
  }
  stat_s_ = static_cast<double>(now_ns - *last_ns_) * 1e-9;
  return stat_s_ > max_gap_s_ || std::exchange(deadline_missed_, false);
}

void ArrivalDetector::reset() {
  last_ns_.reset();
  stat_s_ = 0.0;
  deadline_missed_ = false;
}

// ---------------------------------------------------------------- the monitor

ResidualMonitor::ResidualMonitor(const MonitorConfig& c, int dof, double Ts) {
  for (const auto& k : c.detectors) {
    if (k == "chi2") {
      detectors_.push_back(std::make_unique<ChiSquareDetector>(dof, c.alpha));
    } else if (k == "cusum") {
      detectors_.push_back(std::make_unique<CusumDetector>(dof, c.alpha, c.cusum_bias));
    } else if (k == "window_chi2") {
      detectors_.push_back(std::make_unique<WindowChiSquareDetector>(dof, c.alpha, c.window));
    } else if (k == "mewma") {
      detectors_.push_back(std::make_unique<MewmaDetector>(dof, c.alpha, c.mewma_lambda));
    } else if (k == "watermark") {
      detectors_.push_back(std::make_unique<WatermarkDetector>(
          c.alpha, c.watermark_window > 0 ? c.watermark_window : c.window));
    } else if (k == "sequence") {
      detectors_.push_back(std::make_unique<SequenceDetector>(c.max_missing));
    } else if (k == "arrival") {
      detectors_.push_back(std::make_unique<ArrivalDetector>(
          c.max_interarrival_s > 0.0 ? c.max_interarrival_s : 5.0 * Ts));
    } else if (k == "auth") {
      detectors_.push_back(std::make_unique<AuthFailureDetector>());
    } else {
      throw std::invalid_argument("monitor: unknown detector '" + k + "'");
    }
  }
  alarms_.assign(detectors_.size(), false);
}

namespace {
MonitorConfig residual_only(double alpha, const std::vector<std::string>& kinds,
                            std::optional<double> cusum_bias) {
  MonitorConfig c;
  c.alpha = alpha;
  c.detectors = kinds;
  c.cusum_bias = cusum_bias;
  return c;
}
}  // namespace

ResidualMonitor::ResidualMonitor(int dof, double alpha, const std::vector<std::string>& kinds,
                                 std::optional<double> cusum_bias)
    : ResidualMonitor(residual_only(alpha, kinds, cusum_bias), dof, 0.0) {}

ResidualMonitor::ResidualMonitor(const ResidualMonitor& o) : alarms_(o.alarms_) {
  for (const auto& d : o.detectors_) detectors_.push_back(d->clone());
}

ResidualMonitor& ResidualMonitor::operator=(const ResidualMonitor& o) {
  if (this != &o) *this = ResidualMonitor(o);
  return *this;
}

bool ResidualMonitor::update(const MonitorSample& sample) {
  if (!sample.innovation) throw std::invalid_argument("monitor: a sample needs its innovation");
  bool any = false;
  for (std::size_t i = 0; i < detectors_.size(); ++i) {
    alarms_[i] = detectors_[i]->update(sample);
    any |= alarms_[i];
  }
  return any;
}

bool ResidualMonitor::update(const Innovation& innovation) {
  MonitorSample s;
  s.innovation = &innovation;
  return update(s);
}

bool ResidualMonitor::on_tick(std::int64_t now_ns) {
  bool any = false;
  for (std::size_t i = 0; i < detectors_.size(); ++i) {
    alarms_[i] = detectors_[i]->on_tick(now_ns);
    any |= alarms_[i];
  }
  return any;
}

void ResidualMonitor::on_discarded() {
  for (auto& d : detectors_) d->on_discarded();
}

void ResidualMonitor::on_auth_failure() {
  for (auto& d : detectors_) d->on_auth_failure();
}

void ResidualMonitor::on_deadline_missed() {
  for (auto& d : detectors_) d->on_deadline_missed();
}

}  // namespace ncs
