// Receiver operating characteristics from recorded detector statistics: how often a
// detector's statistic exceeds c·τ (τ its configured threshold) on nominal samples and on
// attacked ones, for every factor c of a fixed logarithmic grid, without rerunning anything.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

namespace ncs {

/// Counts of log10(statistic / threshold) in fixed bins; mergeable across runs by addition.
/// Bin 0 holds ratios below 10^kLowestDecade (zero and negative ones among them), the last
/// bin those at or above 10^kHighestDecade.
class StatisticHistogram {
 public:
  static constexpr int kLowestDecade = -3, kHighestDecade = 3, kBinsPerDecade = 20;
  static constexpr std::size_t kEdges = (kHighestDecade - kLowestDecade) * kBinsPerDecade + 1;
  static constexpr std::size_t kBins = kEdges + 1;
  /// The threshold factor c of edge e: 10^(kLowestDecade + e / kBinsPerDecade).
  static double factor(std::size_t edge);
  /// The edge at c = 1 (the configured threshold).
  static constexpr std::size_t kUnitEdge =
      static_cast<std::size_t>(-kLowestDecade) * kBinsPerDecade;

  void add(double ratio);
  std::uint64_t total() const { return total_; }
  /// Samples whose ratio is at least factor(edge).
  std::uint64_t at_or_above(std::size_t edge) const;
  StatisticHistogram& operator+=(const StatisticHistogram& other);
  bool operator==(const StatisticHistogram& other) const = default;

  /// {"bins": [[index, count], ...]} with the nonzero bins only.
  nlohmann::json to_json() const;
  /// Refuses (std::invalid_argument, naming what) a bin outside 0..kBins−1, a repeated
  /// bin, or a count sum that overflows.
  static StatisticHistogram from_json(const nlohmann::json& j);

 private:
  std::array<std::uint64_t, kBins> counts_{};
  std::uint64_t total_ = 0;
};

struct RocPoint {
  double factor;  ///< threshold c·τ
  double p_false_alarm, p_detection;
};

struct RocCurve {
  std::vector<RocPoint> points;  ///< descending in factor: from (0, 0) towards (1, 1)
  double auc = 0.0;              ///< trapezoidal, through (0, 0) and (1, 1)
  RocPoint operating;            ///< c = 1, the configured threshold
  std::uint64_t null_samples = 0, attacked_samples = 0;
};

/// The curve of P(ratio ≥ c | null) against P(ratio ≥ c | attacked) over the grid's edges;
/// nullopt when either side has no sample.
std::optional<RocCurve> roc_curve(const StatisticHistogram& null,
                                  const StatisticHistogram& attacked);

nlohmann::json to_json(const RocCurve& roc);

}  // namespace ncs
