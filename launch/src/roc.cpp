#include "ncs/launch/roc.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace ncs {

namespace {
const std::array<double, StatisticHistogram::kEdges>& edge_factors() {
  static const auto table = [] {
    std::array<double, StatisticHistogram::kEdges> t{};
    for (std::size_t e = 0; e < t.size(); ++e)
      t[e] = std::pow(10.0, StatisticHistogram::kLowestDecade +
                                static_cast<double>(e) / StatisticHistogram::kBinsPerDecade);
    return t;
  }();
  return table;
}
}  // namespace

double StatisticHistogram::factor(std::size_t edge) { return edge_factors().at(edge); }

void StatisticHistogram::add(double ratio) {
  // Bin 0: below factor(0); bin e + 1: [factor(e), factor(e + 1)), the last one unbounded.
  // The logarithm gives the edge to within rounding; the comparisons make it exact, so a
  // ratio equal to a factor counts as at or above it.
  const auto& f = edge_factors();
  std::size_t bin = 0;
  if (ratio > 0.0) {
    const double x = (std::log10(ratio) - kLowestDecade) * kBinsPerDecade;
    std::size_t e = !(x > 0.0)                             ? 0
                    : x >= static_cast<double>(kEdges - 1) ? kEdges - 1
                                                           : static_cast<std::size_t>(x);
    while (e + 1 < kEdges && ratio >= f[e + 1]) ++e;
    while (e > 0 && ratio < f[e]) --e;
    bin = ratio >= f[e] ? e + 1 : 0;
  }
  ++counts_[bin];
  ++total_;
}

std::uint64_t StatisticHistogram::at_or_above(std::size_t edge) const {
  std::uint64_t n = 0;
  for (std::size_t b = edge + 1; b < kBins; ++b) n += counts_[b];
  return n;
}

StatisticHistogram& StatisticHistogram::operator+=(const StatisticHistogram& o) {
  for (std::size_t b = 0; b < kBins; ++b) counts_[b] += o.counts_[b];
  total_ += o.total_;
  return *this;
}

nlohmann::json StatisticHistogram::to_json() const {
  nlohmann::json bins = nlohmann::json::array();
  for (std::size_t b = 0; b < kBins; ++b)
    if (counts_[b] != 0) bins.push_back({b, counts_[b]});
  return {{"bins", bins}};
}

StatisticHistogram StatisticHistogram::from_json(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("bins") || !j["bins"].is_array())
    throw std::invalid_argument("a histogram is {\"bins\": [[index, count], ...]}");
  StatisticHistogram h;
  std::array<bool, kBins> seen{};
  for (const auto& e : j["bins"]) {
    if (!e.is_array() || e.size() != 2 || !e[0].is_number_unsigned() || !e[1].is_number_unsigned())
      throw std::invalid_argument("a histogram bin is [index, count] of two unsigned integers");
    const auto b = e[0].get<std::uint64_t>();
    const auto c = e[1].get<std::uint64_t>();
    if (b >= kBins)
      throw std::invalid_argument("histogram bin " + std::to_string(b) + " outside 0.." +
                                  std::to_string(kBins - 1));
    if (seen[b]) throw std::invalid_argument("histogram bin " + std::to_string(b) + " repeated");
    seen[b] = true;
    if (c > std::numeric_limits<std::uint64_t>::max() - h.total_)
      throw std::invalid_argument("histogram counts overflow");
    h.counts_[b] = c;
    h.total_ += c;
  }
  return h;
}

std::optional<RocCurve> roc_curve(const StatisticHistogram& null,
                                  const StatisticHistogram& attacked) {
  if (null.total() == 0 || attacked.total() == 0) return std::nullopt;
  RocCurve roc;
  roc.null_samples = null.total();
  roc.attacked_samples = attacked.total();
  const auto n0 = static_cast<double>(null.total()), n1 = static_cast<double>(attacked.total());
  const auto point = [&](std::size_t e) {
    return RocPoint{StatisticHistogram::factor(e), static_cast<double>(null.at_or_above(e)) / n0,
                    static_cast<double>(attacked.at_or_above(e)) / n1};
  };
  // (0, 0) above the highest edge, then each edge downwards, then (1, 1) below the lowest
  // (every sample, zero statistics included, alarms at a threshold of zero).
  roc.points.push_back({std::numeric_limits<double>::infinity(), 0.0, 0.0});
  for (std::size_t e = StatisticHistogram::kEdges; e-- > 0;) roc.points.push_back(point(e));
  roc.points.push_back({0.0, 1.0, 1.0});
  for (std::size_t i = 1; i < roc.points.size(); ++i) {
    const auto& a = roc.points[i - 1];
    const auto& b = roc.points[i];
    roc.auc += 0.5 * (b.p_false_alarm - a.p_false_alarm) * (a.p_detection + b.p_detection);
  }
  roc.operating = point(StatisticHistogram::kUnitEdge);
  return roc;
}

nlohmann::json to_json(const RocCurve& roc) {
  nlohmann::json factor = nlohmann::json::array(), pfa = nlohmann::json::array(),
                 pd = nlohmann::json::array();
  // The two end points are implied; the JSON carries the grid's edges.
  for (std::size_t i = 1; i + 1 < roc.points.size(); ++i) {
    factor.push_back(roc.points[i].factor);
    pfa.push_back(roc.points[i].p_false_alarm);
    pd.push_back(roc.points[i].p_detection);
  }
  return {{"threshold_factor", factor},
          {"p_false_alarm", pfa},
          {"p_detection", pd},
          {"auc", roc.auc},
          {"operating_point",
           {{"p_false_alarm", roc.operating.p_false_alarm},
            {"p_detection", roc.operating.p_detection}}},
          {"null_samples", roc.null_samples},
          {"attacked_samples", roc.attacked_samples}};
}

}  // namespace ncs
