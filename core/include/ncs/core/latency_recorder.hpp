// Latencies of one path [ns]: nearest-rank percentiles and a log-spaced histogram, the
// same whether the launcher measured them or a process reported them in its counters.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ncs/core/counters.hpp"

namespace ncs {

class LatencyRecorder {
 public:
  /// Histogram bins: 10 per decade from 1 µs to 10 s; below and above land in the ends.
  static constexpr int kBinsPerDecade = 10, kDecades = 7, kBins = kBinsPerDecade * kDecades;
  /// Lower edge of bin i [µs] (i = kBins: the upper edge of the last bin).
  static double edge_us(int i);

  struct Summary {
    std::uint64_t count = 0;
    std::optional<std::int64_t> p50_ns, p99_ns, max_ns;  ///< empty without samples
    std::array<std::uint64_t, kBins> bins{};
  };

  void add(std::int64_t ns) { ns_.push_back(ns); }
  std::size_t count() const { return ns_.size(); }
  /// O(count): call it once at the end, not per sample.
  Summary summary() const;

  /// The summary as counters: PREFIX.count, .p50_ns, .p99_ns, .max_ns (with samples) and
  /// .bin.I for each non-empty bin I.
  static void append_counters(const Summary& s, const std::string& prefix, CounterList& out);
  /// The summary back from a process's counters: empty without PREFIX.count. A negative or
  /// out-of-range entry (a process is not trusted to be sane) is left out and counted in
  /// `refused`.
  static std::optional<Summary> from_counters(const std::map<std::string, std::int64_t>& counters,
                                              const std::string& prefix, std::uint64_t& refused);

 private:
  std::vector<std::int64_t> ns_;
};

}  // namespace ncs
