#include "ncs/launch/detection_verdict.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "ncs/estimator/detectors.hpp"

namespace ncs {

namespace {

// P(Bin(n, p) ≥ c).
double upper_tail(std::uint64_t n, double p, std::uint64_t c) {
  if (c == 0) return 1.0;
  if (c > n) return 0.0;
  const boost::math::binomial_distribution<double> bin(static_cast<double>(n), p);
  return boost::math::cdf(boost::math::complement(bin, static_cast<double>(c - 1)));
}

// The smallest x in [lo, hi] with pred(x), for pred false then true along [lo, hi] and
// pred(hi) true: galloping from lo, then bisection, so O(log(x − lo)) calls.
template <class Predicate>
std::uint64_t first_true(std::uint64_t lo, std::uint64_t hi, Predicate pred) {
  if (pred(lo)) return lo;
  std::uint64_t step = 1, below = lo;  // pred(below) is false
  std::uint64_t at = lo;
  while (true) {
    at = hi - below > step ? below + step : hi;
    if (at == hi || pred(at)) break;
    below = at;
    step *= 2;
  }
  // pred(below) false, pred(at) true (at == hi: true by the contract).
  while (at - below > 1) {
    const std::uint64_t mid = below + (at - below) / 2;
    if (pred(mid)) {
      at = mid;
    } else {
      below = mid;
    }
  }
  return at;
}

void check_rate(double rate, const char* who) {
  if (!(rate >= 0.0 && rate <= 1.0))
    throw std::invalid_argument(fmt::format("{}: false-alarm rate {} is not in [0, 1]", who, rate));
}

// How much likelier than α an alarm is right after a restart under H0 (1: no more than
// α). mewma: one sample after a restart m = λ w and c = λ², so T² = |w|² ~ χ²_p exactly,
// against a threshold h below the χ²_p quantile of α (h makes the run length 1/α).
double restart_alarm_excess(const Detector& detector) {
  const auto* mewma = dynamic_cast<const MewmaDetector*>(&detector);
  if (mewma == nullptr) return 1.0;
  const auto& cal = mewma->calibration();
  const boost::math::chi_squared_distribution<double> chi(cal.dof);
  return std::max(1.0, boost::math::cdf(boost::math::complement(chi, cal.threshold)) / cal.alpha);
}

}  // namespace

double prefix_crossing_probability(std::uint64_t n, double rate, double level) {
  check_rate(rate, "prefix_crossing_probability");
  if (n == 0) return 0.0;
  if (level >= 1.0) return 1.0;  // every prefix has p_n ≤ 1
  if (rate == 0.0) return 0.0;   // no alarm ever: every p_n is 1
  if (rate == 1.0) return 0.0;   // every sample alarms: p_n = P(Bin(n, 1) ≥ n) = 1
  // not_crossed[s]: probability of S_j = s with no prefix j ≤ current crossing yet. The
  // boundary c(j) (smallest c with P(Bin(j, p) ≥ c) ≤ level) never falls and rises by at
  // most one per sample, so the vector grows by one state at most.
  // P(Bin(j, p) ≥ c) grows with j and falls with c, so where the boundary rises is found by
  // bisection: O(c(n) log n) tail evaluations, where one per sample was most of the time
  // of a long window's verdict. The last boundary is the largest: both vectors are sized
  // for it once, where assign() would reallocate at every new state.
  const auto above = [&](std::uint64_t j, std::uint64_t c) {
    return upper_tail(j, rate, c) > level;
  };
  // The first j ≥ from with above(j, c), or n + 1.
  const auto next_rise = [&](std::uint64_t from, std::uint64_t c) {
    return first_true(from, n + 1, [&](std::uint64_t j) { return j > n || above(j, c); });
  };
  const std::uint64_t last_boundary =
      first_true(1, n + 1, [&](std::uint64_t c) { return !above(n, c); });
  std::vector<double> not_crossed, next;
  not_crossed.reserve(static_cast<std::size_t>(last_boundary) + 1);
  next.reserve(static_cast<std::size_t>(last_boundary) + 1);
  not_crossed.push_back(1.0);
  std::uint64_t boundary = 1;
  std::uint64_t rise = next_rise(1, boundary);
  double crossed = 0.0;
  for (std::uint64_t j = 1; j <= n; ++j) {
    next.assign(not_crossed.size() + 1, 0.0);
    for (std::size_t s = 0; s < not_crossed.size(); ++s) {
      next[s] += not_crossed[s] * (1.0 - rate);
      next[s + 1] += not_crossed[s] * rate;
    }
    if (j == rise) {
      while (above(j, boundary)) ++boundary;
      rise = next_rise(j + 1, boundary);
    }
    for (std::size_t s = static_cast<std::size_t>(boundary); s < next.size(); ++s)
      crossed += next[s];
    if (next.size() > boundary) next.resize(static_cast<std::size_t>(boundary));
    not_crossed.swap(next);
  }
  return std::min(1.0, crossed);
}

DetectionVerdict sequential_binomial_test(const std::vector<std::uint64_t>& alarm_positions,
                                          std::uint64_t n, double rate, double confidence) {
  check_rate(rate, "sequential_binomial_test");
  if (!(confidence > 0.0 && confidence < 1.0))
    throw std::invalid_argument(
        fmt::format("sequential_binomial_test: confidence {} is not in (0, 1)", confidence));
  for (std::size_t j = 0; j < alarm_positions.size(); ++j) {
    if (alarm_positions[j] >= n || (j > 0 && alarm_positions[j] <= alarm_positions[j - 1]))
      throw std::invalid_argument(fmt::format(
          "sequential_binomial_test: alarm position {} (the {}th) is not increasing and below {}",
          alarm_positions[j], j + 1, n));
  }
  DetectionVerdict v;
  v.confidence = confidence;
  v.counted_samples = n;
  v.counted_alarms = alarm_positions.size();
  v.expected_alarms = static_cast<double>(n) * rate;
  if (alarm_positions.empty()) return v;
  const double reject_at = 1.0 - confidence;
  if (rate == 0.0) {  // any alarm is impossible under the null
    v.p_value = 0.0;
    v.detected = true;
    v.decided_at = alarm_positions.front();
    return v;
  }
  // Running minimum of the prefix p-values, taken at the alarms (between alarms p_n grows).
  std::vector<double> running_min(alarm_positions.size());
  double m = 1.0;
  for (std::size_t j = 0; j < alarm_positions.size(); ++j) {
    m = std::min(m, upper_tail(alarm_positions[j] + 1, rate, j + 1));
    running_min[j] = m;
  }
  v.p_value = prefix_crossing_probability(n, rate, m);
  v.detected = v.p_value <= reject_at;
  if (!v.detected) return v;
  // The crossing probability falls with the running minimum: the first alarm whose prefix
  // already rejects is found by bisection over the alarms.
  std::size_t lo = 0, hi = alarm_positions.size() - 1;  // hi rejects
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (prefix_crossing_probability(n, rate, running_min[mid]) <= reject_at) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  v.decided_at = alarm_positions[hi];
  return v;
}

AlarmNullModel alarm_null_model(const Detector& detector, double alpha, std::uint64_t pre_alarms,
                                std::uint64_t pre_samples, double confidence) {
  AlarmNullModel m;
  m.test_confidence = confidence;
  if (detector.alarms_only_under_attack()) {
    m.rate = 0.0;
    m.description = "no false alarms: a genuine sender never fails authentication";
    return m;
  }
  if (!detector.alpha_calibrated()) {
    // A fixed limit has no rate of its own (it depends on the link): measure it before the
    // attack. Half the error budget bounds the rate (one-sided Clopper–Pearson), half goes
    // to the test, so the verdict's false-positive rate stays ≤ 1 − confidence.
    if (pre_samples == 0 || pre_alarms > pre_samples) {
      m.usable = false;
      m.rate = 1.0;
      m.description = "none: a fixed limit and no samples before the attack to measure its rate";
      return m;
    }
    const double half = 0.5 * (1.0 - confidence);
    m.rate = pre_alarms == pre_samples
                 ? 1.0
                 : boost::math::binomial_distribution<double>::find_upper_bound_on_p(
                       static_cast<double>(pre_samples), static_cast<double>(pre_alarms), half);
    m.test_confidence = 1.0 - half;
    m.description = fmt::format(
        "Bernoulli at the {:g} % upper bound of its rate before the attack ({} / {} samples)",
        100.0 * (1.0 - half), pre_alarms, pre_samples);
    return m;
  }
  m.rate = alpha;
  if (detector.alarm_memory() > 1) {
    // Windows of W samples that share no sample have independent statistics under H0:
    // count every W-th sample, each an exact Bernoulli(α).
    m.stride = static_cast<std::uint64_t>(detector.alarm_memory());
    m.description =
        fmt::format("Bernoulli(alpha) at every {}th sample (disjoint windows)", m.stride);
  } else {
    // chi2: independent Bernoulli(α) exactly. cusum, mewma: their statistic restarts after
    // an alarm, so alarms are a renewal process of rate α whose counts are no more
    // dispersed than binomial ones (checked against a Monte Carlo in test_detection_verdict).
    m.description = "Bernoulli(alpha) at every sample";
  }
  if (const double excess = restart_alarm_excess(detector); excess > 1.0) {
    // mewma: alarms right after a restart are likelier than α, so they cluster a little
    // (the binomial test at 99 % has a size of 1.2 % in Monte Carlo); spend the budget as
    // if every alarm had that excess.
    m.test_confidence = 1.0 - (1.0 - confidence) / excess;
    m.description +=
        fmt::format(", tested at {:.3g} %: an alarm right after a restart is {:.3g} times likelier",
                    100.0 * m.test_confidence, excess);
  }
  return m;
}

std::pair<double, double> wilson_interval(std::uint64_t successes, std::uint64_t trials,
                                          double confidence) {
  if (trials == 0) return {0.0, 1.0};
  const double z =
      boost::math::quantile(boost::math::normal_distribution<double>(), 0.5 * (1.0 + confidence));
  const double n = static_cast<double>(trials), p = static_cast<double>(successes) / n;
  const double z2 = z * z;
  const double centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
  const double half = z / (1.0 + z2 / n) * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

MeanInterval mean_interval(const std::vector<double>& values, double confidence) {
  MeanInterval m;
  m.n = values.size();
  if (m.n == 0) return {std::nan(""), std::nan(""), 0};
  const double n = static_cast<double>(m.n);
  m.mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  if (m.n < 2) return {m.mean, std::nan(""), m.n};
  double ss = 0.0;
  for (const double v : values) ss += (v - m.mean) * (v - m.mean);
  const double t = boost::math::quantile(boost::math::students_t_distribution<double>(n - 1.0),
                                         0.5 * (1.0 + confidence));
  m.half = t * std::sqrt(ss / (n - 1.0) / n);
  return m;
}

}  // namespace ncs
