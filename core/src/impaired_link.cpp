#include "ncs/core/impaired_link.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace ncs {

namespace {

void require_probability(double p, const char* field) {
  if (!(p >= 0.0 && p <= 1.0)) {  // written so NaN fails too
    throw std::invalid_argument(fmt::format("{} must be in [0, 1], got {}", field, p));
  }
}

// Upper bound keeps every duration representable in int64 nanoseconds (~292 years).
constexpr double kMaxSeconds = 1e6;

void require_duration(double s, const char* field) {
  if (!(s >= 0.0 && s <= kMaxSeconds)) {
    throw std::invalid_argument(
        fmt::format("{} must be in [0, {:g}] s, got {}", field, kMaxSeconds, s));
  }
}

std::int64_t to_ns(double s) { return std::llround(s * 1e9); }

const ImpairmentConfig& validated(const ImpairmentConfig& c) {
  c.validate();
  return c;
}

std::string stream(std::string_view link, const char* effect) {
  return "link." + std::string(link) + "." + effect;
}

}  // namespace

void ImpairmentConfig::validate() const {
  require_duration(delay_s, "delay_s");
  require_duration(jitter_s, "jitter_s");
  require_duration(late_after_s, "late_after_s");
  require_probability(loss, "loss");
  require_probability(duplicate, "duplicate");
  require_probability(reorder, "reorder");
  if (burst) {
    require_probability(burst->p_good_bad, "burst.p_good_bad");
    require_probability(burst->p_bad_good, "burst.p_bad_good");
    require_probability(burst->loss_good, "burst.loss_good");
    require_probability(burst->loss_bad, "burst.loss_bad");
  }
  // 0 = unlimited; otherwise at least 1 bit/s so a frame's serialisation time stays finite.
  if (!(rate_bps == 0.0 || (rate_bps >= 1.0 && std::isfinite(rate_bps)))) {
    throw std::invalid_argument(
        fmt::format("rate_bps must be 0 (unlimited) or a finite value >= 1, got {}", rate_bps));
  }
  if (jitter != JitterDistribution::kUniform && jitter != JitterDistribution::kNormal &&
      jitter != JitterDistribution::kExponential) {
    throw std::invalid_argument("jitter must be uniform, normal or exponential");
  }
}

ImpairedLink::ImpairedLink(const ImpairmentConfig& config, std::uint64_t seed,
                           std::string_view link_name)
    : config_(validated(config)),
      delay_ns_(to_ns(config.delay_s)),
      jitter_ns_(config.jitter_s * 1e9),
      ns_per_bit_(config.rate_bps > 0 ? 1e9 / config.rate_bps : 0.0),
      late_after_ns_(to_ns(config.late_after_s)),
      loss_rng_(seed, stream(link_name, "loss")),
      jitter_rng_(seed, stream(link_name, "jitter")),
      duplicate_rng_(seed, stream(link_name, "duplicate")),
      reorder_rng_(seed, stream(link_name, "reorder")) {}

bool ImpairedLink::lose() {
  if (!config_.burst) return loss_rng_.bernoulli(config_.loss);
  const GilbertElliott& ge = *config_.burst;
  bad_ = loss_rng_.bernoulli(bad_ ? 1.0 - ge.p_bad_good : ge.p_good_bad);
  return loss_rng_.bernoulli(bad_ ? ge.loss_bad : ge.loss_good);
}

std::int64_t ImpairedLink::propagation_ns() {
  double jitter = 0.0;
  if (jitter_ns_ > 0.0) {
    switch (config_.jitter) {
      case JitterDistribution::kUniform:
        jitter = jitter_ns_ * (2.0 * jitter_rng_.uniform() - 1.0);
        break;
      case JitterDistribution::kNormal:
        jitter = jitter_ns_ * jitter_rng_.normal();
        break;
      case JitterDistribution::kExponential:
        jitter = jitter_rng_.exponential(jitter_ns_);
        break;
    }
  }
  // Clamp: a message never arrives before it was sent.
  return std::max<std::int64_t>(0, delay_ns_ + std::llround(jitter));
}

ImpairedLink::Decision ImpairedLink::offer_bits(std::int64_t send_ns, std::uint64_t bits) {
  ++counters_.sent;
  // Every enabled effect draws for every message, dropped or not, so message i sees the same
  // jitter, reorder and duplicate draws whatever the other effects are set to.
  const bool lost = lose();
  const bool skip_delay = reorder_rng_.bernoulli(config_.reorder);
  const std::int64_t propagation = propagation_ns();
  const bool twice = duplicate_rng_.bernoulli(config_.duplicate);
  Decision d;
  if (lost) {
    ++counters_.dropped;
    return d;
  }

  std::int64_t finish = send_ns;
  if (ns_per_bit_ > 0.0) {
    finish =
        std::max(send_ns, link_free_ns_) + std::llround(static_cast<double>(bits) * ns_per_bit_);
    link_free_ns_ = finish;
  }
  const std::int64_t t = finish + (skip_delay ? 0 : propagation);

  d.delivery_ns = {t, t + 1};
  d.copies = twice ? 2 : 1;
  d.reordered = t < latest_delivery_ns_;
  d.late = late_after_ns_ > 0 && t - send_ns > late_after_ns_;

  latest_delivery_ns_ = std::max(latest_delivery_ns_, t);
  counters_.delivered += static_cast<std::uint64_t>(d.copies);
  counters_.duplicated += twice ? 1u : 0u;
  counters_.reordered += d.reordered ? 1u : 0u;
  counters_.late += d.late ? 1u : 0u;
  return d;
}

}  // namespace ncs
