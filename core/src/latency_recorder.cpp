#include "ncs/core/latency_recorder.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>

namespace ncs {

double LatencyRecorder::edge_us(int i) {
  return std::pow(10.0, static_cast<double>(i) / kBinsPerDecade);
}

LatencyRecorder::Summary LatencyRecorder::summary() const {
  Summary s;
  s.count = ns_.size();
  std::array<double, kBins + 1> edges{};
  for (int i = 0; i <= kBins; ++i) edges[static_cast<std::size_t>(i)] = edge_us(i);
  for (const auto v : ns_) {
    const double us = static_cast<double>(v) * 1e-3;
    const auto it = std::upper_bound(edges.begin(), edges.end(), us);
    const auto bin = std::clamp<std::ptrdiff_t>(it - edges.begin() - 1, 0, kBins - 1);
    ++s.bins[static_cast<std::size_t>(bin)];
  }
  if (ns_.empty()) return s;
  std::vector<std::int64_t> v = ns_;
  // Nearest-rank percentiles: the value below which that share of samples falls.
  auto rank = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
    return v[i];
  };
  s.p50_ns = rank(0.50);
  s.p99_ns = rank(0.99);
  s.max_ns = *std::max_element(v.begin(), v.end());
  return s;
}

void LatencyRecorder::append_counters(const Summary& s, const std::string& prefix,
                                      CounterList& out) {
  add_counter(out, prefix + ".count", s.count);
  if (s.p50_ns) out.emplace_back(prefix + ".p50_ns", *s.p50_ns);
  if (s.p99_ns) out.emplace_back(prefix + ".p99_ns", *s.p99_ns);
  if (s.max_ns) out.emplace_back(prefix + ".max_ns", *s.max_ns);
  for (int i = 0; i < kBins; ++i)
    if (s.bins[static_cast<std::size_t>(i)] > 0)
      add_counter(out, prefix + ".bin." + std::to_string(i), s.bins[static_cast<std::size_t>(i)]);
}

std::optional<LatencyRecorder::Summary> LatencyRecorder::from_counters(
    const std::map<std::string, std::int64_t>& counters, const std::string& prefix,
    std::uint64_t& refused) {
  const auto count = counters.find(prefix + ".count");
  if (count == counters.end()) return std::nullopt;
  if (count->second < 0) {
    ++refused;
    return std::nullopt;
  }
  Summary s;
  s.count = static_cast<std::uint64_t>(count->second);
  auto value = [&](const char* name) -> std::optional<std::int64_t> {
    const auto it = counters.find(prefix + name);
    if (it == counters.end()) return std::nullopt;
    if (it->second < 0) {
      ++refused;
      return std::nullopt;
    }
    return it->second;
  };
  if (s.count > 0) {
    s.p50_ns = value(".p50_ns");
    s.p99_ns = value(".p99_ns");
    s.max_ns = value(".max_ns");
  }
  const std::string bin_prefix = prefix + ".bin.";
  for (auto it = counters.lower_bound(bin_prefix);
       it != counters.end() && std::string_view(it->first).starts_with(bin_prefix); ++it) {
    const std::string_view index(it->first.data() + bin_prefix.size(),
                                 it->first.size() - bin_prefix.size());
    int i = -1;
    if (!index.empty() && index.size() <= 2 &&
        std::all_of(index.begin(), index.end(), [](char c) { return c >= '0' && c <= '9'; }))
      i = std::stoi(std::string(index));
    // One spelling per bin: "05" would overwrite bin 5's count unseen.
    if (i < 0 || i >= kBins || std::to_string(i) != index || it->second < 0) {
      ++refused;
      continue;
    }
    s.bins[static_cast<std::size_t>(i)] = static_cast<std::uint64_t>(it->second);
  }
  return s;
}

}  // namespace ncs
