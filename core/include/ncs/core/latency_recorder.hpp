// Latencies of one path [ns]: nearest-rank percentiles and a log-spaced histogram, the
// same whether the launcher measured them or a process reported them in its counters.
// Memory is bounded whatever the run's length: the first kExactSamples latencies are kept
// (exact percentiles), later ones only in buckets 2^-10 of their value wide.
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

  /// Latencies kept one by one; past them a recorder keeps buckets (8 MiB of latencies, a
  /// 1 kHz loop's first 17 minutes).
  static constexpr std::size_t kExactSamples = std::size_t{1} << 20;
  /// A bucket past kExactSamples spans 2^-kSubBucketBits of its values (1 ns below 1024 ns).
  static constexpr int kSubBucketBits = 10;

  struct Summary {
    std::uint64_t count = 0;
    std::optional<std::int64_t> p50_ns, p99_ns, max_ns;  ///< empty without samples
    std::array<std::uint64_t, kBins> bins{};
    /// Every latency was kept: p50 and p99 are exact. Otherwise each is within 2^-11 of
    /// its value (exact where its bucket held one value). max and bins are always exact.
    bool exact = true;
  };

  /// `exact_samples`: how many latencies to keep one by one (tests make it small).
  explicit LatencyRecorder(std::size_t exact_samples = kExactSamples)
      : exact_samples_(exact_samples) {}

  void add(std::int64_t ns);
  std::uint64_t count() const { return count_; }
  /// O(count) while exact, O(buckets) after: call it once at the end, not per sample.
  Summary summary() const;

  /// The summary as counters: PREFIX.count, .p50_ns, .p99_ns, .max_ns (with samples),
  /// .approximate = 1 (when not exact) and .bin.I for each non-empty bin I.
  static void append_counters(const Summary& s, const std::string& prefix, CounterList& out);
  /// The summary back from a process's counters: empty without PREFIX.count. A negative or
  /// out-of-range entry (a process is not trusted to be sane) is left out and counted in
  /// `refused`.
  static std::optional<Summary> from_counters(const std::map<std::string, std::int64_t>& counters,
                                              const std::string& prefix, std::uint64_t& refused);

 private:
  // Latencies by magnitude [ns]: octave 0 holds 0..1023 in 1 ns buckets, octave j ≥ 1
  // holds [2^(j+9), 2^(j+10)) in 1024 buckets. An octave is allocated when first used.
  struct Buckets {
    struct Bucket {
      std::uint64_t n = 0;
      std::uint64_t least = 0, greatest = 0;  // of the magnitudes it counted
    };
    std::vector<std::vector<Bucket>> octaves;
    void add(std::uint64_t magnitude);
  };
  void bucket(std::int64_t ns);  // into positive_ or negative_

  std::size_t exact_samples_;
  std::vector<std::int64_t> ns_;  // while count_ ≤ exact_samples_, then empty
  Buckets positive_, negative_;   // after (negative: a clock that stepped back)
  std::uint64_t count_ = 0;
  std::int64_t max_ = 0;
  std::array<std::uint64_t, kBins> bins_{};
};

}  // namespace ncs
