#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <boost/random/normal_distribution.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "ncs/core/splitmix.hpp"
#include "ncs/core/state_space.hpp"
#include "ncs/estimator/calibration.hpp"

namespace ncs {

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

// One cache entry: the key (format, version, p, λ, α) and the result. JSON numbers carry
// doubles exactly (nlohmann writes the shortest round-trip form).
nlohmann::json cache_entry(const MewmaCalibration& c) {
  return {{"format", "ncs-mewma-calibration"},
          {"version", kMewmaCalibrationVersion},
          {"p", c.dof},
          {"lambda", c.lambda},
          {"alpha", c.alpha},
          {"threshold", c.threshold},
          {"arl", c.arl},
          {"arl_std_error", c.arl_std_error},
          {"paths", c.paths},
          {"path_length", c.path_length},
          {"seed", c.seed}};
}

// Parses a cache entry; nullopt when it is not one for exactly (p, λ, α, version).
std::optional<MewmaCalibration> parse_cache_entry(const std::string& text, int dof, double lambda,
                                                  double alpha) {
  const auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return std::nullopt;
  const auto number = [&](const char* key) { return j.contains(key) && j[key].is_number(); };
  const auto whole = [&](const char* key) {
    return j.contains(key) && j[key].is_number_unsigned();
  };
  if (j.value("format", "") != "ncs-mewma-calibration" || !whole("version") || !whole("p") ||
      !number("lambda") || !number("alpha") || !number("threshold") || !number("arl") ||
      !number("arl_std_error") || !whole("paths") || !whole("path_length") || !whole("seed"))
    return std::nullopt;
  if (j["version"].get<int>() != kMewmaCalibrationVersion || j["p"].get<int>() != dof ||
      j["lambda"].get<double>() != lambda || j["alpha"].get<double>() != alpha)
    return std::nullopt;
  MewmaCalibration c;
  c.dof = dof;
  c.lambda = lambda;
  c.alpha = alpha;
  c.threshold = j["threshold"].get<double>();
  c.arl = j["arl"].get<double>();
  c.arl_std_error = j["arl_std_error"].get<double>();
  if (!(c.threshold > 0.0) || !std::isfinite(c.threshold) || !std::isfinite(c.arl))
    return std::nullopt;
  c.paths = j["paths"].get<int>();
  c.path_length = j["path_length"].get<std::uint64_t>();
  c.seed = j["seed"].get<std::uint64_t>();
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
    out << cache_entry(c).dump(2) << '\n';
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
  if (!in) return std::nullopt;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_cache_entry(text, dof, lambda, alpha);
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
                               : fmt::format("{}/mewma-v{}-p{}-lambda{:a}-alpha{:a}.json", dir,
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

}  // namespace ncs
