#include "ncs/core/latency_recorder.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <string_view>

namespace ncs {

double LatencyRecorder::edge_us(int i) {
  return std::pow(10.0, static_cast<double>(i) / kBinsPerDecade);
}

namespace {

// Octave and bucket of a magnitude [ns]: see LatencyRecorder::Buckets.
constexpr int kSub = LatencyRecorder::kSubBucketBits;
constexpr std::uint64_t kPerOctave = std::uint64_t{1} << kSub;

std::pair<std::size_t, std::size_t> bucket_of(std::uint64_t m) {
  if (m < kPerOctave) return {0, static_cast<std::size_t>(m)};
  const int e = std::bit_width(m) - 1;  // m in [2^e, 2^(e+1)), e ≥ kSub
  return {static_cast<std::size_t>(e - kSub + 1),
          static_cast<std::size_t>((m >> (e - kSub)) - kPerOctave)};
}

// The magnitudes bucket (octave, index) spans, [first, last].
std::pair<std::uint64_t, std::uint64_t> bucket_span(std::size_t octave, std::size_t index) {
  if (octave == 0) return {index, index};
  const int shift = static_cast<int>(octave) - 1;
  const std::uint64_t first = (kPerOctave + index) << shift;
  return {first, first + ((std::uint64_t{1} << shift) - 1)};
}

}  // namespace

void LatencyRecorder::Buckets::add(std::uint64_t magnitude) {
  const auto [octave, index] = bucket_of(magnitude);
  if (octaves.size() <= octave) octaves.resize(octave + 1);
  auto& o = octaves[octave];
  if (o.empty()) o.resize(kPerOctave);
  Bucket& b = o[index];
  if (b.n == 0 || magnitude < b.least) b.least = magnitude;
  if (b.n == 0 || magnitude > b.greatest) b.greatest = magnitude;
  ++b.n;
}

void LatencyRecorder::add(std::int64_t ns) {
  max_ = count_ == 0 ? ns : std::max(max_, ns);
  ++count_;
  static const auto edges = [] {
    std::array<double, kBins + 1> e{};
    for (int i = 0; i <= kBins; ++i) e[static_cast<std::size_t>(i)] = edge_us(i);
    return e;
  }();
  const double us = static_cast<double>(ns) * 1e-3;
  const auto it = std::upper_bound(edges.begin(), edges.end(), us);
  ++bins_[static_cast<std::size_t>(
      std::clamp<std::ptrdiff_t>(it - edges.begin() - 1, 0, kBins - 1))];
  if (count_ <= exact_samples_) {
    ns_.push_back(ns);
    return;
  }
  // The first latency past the cap moves the kept ones into the buckets, before the
  // vector would grow past it.
  for (const auto v : ns_) bucket(v);
  std::vector<std::int64_t>().swap(ns_);
  bucket(ns);
}

void LatencyRecorder::bucket(std::int64_t ns) {
  if (ns >= 0) {
    positive_.add(static_cast<std::uint64_t>(ns));
  } else {
    negative_.add(0 - static_cast<std::uint64_t>(ns));  // also right for INT64_MIN
  }
}

LatencyRecorder::Summary LatencyRecorder::summary() const {
  Summary s;
  s.count = count_;
  s.bins = bins_;
  if (count_ == 0) return s;
  s.max_ns = max_;
  // Nearest-rank percentiles: the value below which that share of samples falls.
  const auto rank_of = [&](double q) {
    return static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_))) - 1;
  };
  if (count_ <= exact_samples_) {
    std::vector<std::int64_t> v = ns_;
    const auto at = [&](std::uint64_t i) {
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
      return v[i];
    };
    s.p50_ns = at(rank_of(0.50));
    s.p99_ns = at(rank_of(0.99));
    return s;
  }
  s.exact = false;
  // The bucket holding rank i, walking the values upwards: the negative magnitudes from
  // the greatest, then the positive from the least. Its midpoint stands for the value,
  // kept within what the bucket counted (exact for a bucket of one value).
  const auto stand_in = [](const Buckets::Bucket& b, std::size_t octave, std::size_t index) {
    const auto [first, last] = bucket_span(octave, index);
    return std::clamp(first + (last - first) / 2, b.least, b.greatest);
  };
  const auto at = [&](std::uint64_t i) -> std::int64_t {
    std::uint64_t below = 0;
    const auto& neg = negative_.octaves;
    for (std::size_t o = neg.size(); o-- > 0;)
      for (std::size_t j = neg[o].size(); j-- > 0;)
        if (neg[o][j].n > 0 && (below += neg[o][j].n) > i)
          return static_cast<std::int64_t>(0 - stand_in(neg[o][j], o, j));
    const auto& pos = positive_.octaves;
    for (std::size_t o = 0; o < pos.size(); ++o)
      for (std::size_t j = 0; j < pos[o].size(); ++j)
        if (pos[o][j].n > 0 && (below += pos[o][j].n) > i)
          return static_cast<std::int64_t>(stand_in(pos[o][j], o, j));
    return max_;  // unreachable: the buckets count every latency
  };
  s.p50_ns = at(rank_of(0.50));
  s.p99_ns = at(rank_of(0.99));
  return s;
}

void LatencyRecorder::append_counters(const Summary& s, const std::string& prefix,
                                      CounterList& out) {
  add_counter(out, prefix + ".count", s.count);
  if (s.p50_ns) out.emplace_back(prefix + ".p50_ns", *s.p50_ns);
  if (s.p99_ns) out.emplace_back(prefix + ".p99_ns", *s.p99_ns);
  if (s.max_ns) out.emplace_back(prefix + ".max_ns", *s.max_ns);
  if (!s.exact) out.emplace_back(prefix + ".approximate", 1);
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
  if (const auto approximate = counters.find(prefix + ".approximate");
      approximate != counters.end()) {
    // Only 1 means anything; anything else is refused and read as approximate, the claim
    // that promises less.
    if (approximate->second != 1) ++refused;
    s.exact = false;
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
