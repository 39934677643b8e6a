// Per-link netem-like impairment at the sender: decides drop and delivery time(s) per message.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>

#include "ncs/core/random.hpp"

namespace ncs {

/// Shape of the jitter added to the constant delay; its scale is ImpairmentConfig::jitter_s.
enum class JitterDistribution {
  kUniform,      ///< uniform on [-jitter_s, +jitter_s]
  kNormal,       ///< normal, mean 0, standard deviation jitter_s
  kExponential,  ///< exponential, mean jitter_s (only ever adds delay)
};

/// Two-state Markov burst loss. The state moves once per offered message; every probability is
/// per message, in [0, 1]. The link starts in the good state. Long-run loss rate:
///   π_bad = p_good_bad / (p_good_bad + p_bad_good),
///   loss  = (1 − π_bad) · loss_good + π_bad · loss_bad.
struct GilbertElliott {
  double p_good_bad = 0;  ///< P(good → bad) per message
  double p_bad_good = 1;  ///< P(bad → good) per message; mean bad run = 1 / p_bad_good messages
  double loss_good = 0;   ///< loss probability in the good state
  double loss_bad = 1;    ///< loss probability in the bad state
};

/// What one link does to the messages sent over it. Times in seconds, each in [0, 1e6];
/// probabilities in [0, 1]; rate 0 or >= 1 bit/s.
struct ImpairmentConfig {
  double delay_s = 0;   ///< constant one-way delay [s], >= 0
  double jitter_s = 0;  ///< jitter scale [s], >= 0; meaning depends on `jitter`
  JitterDistribution jitter = JitterDistribution::kUniform;
  double loss = 0;                      ///< Bernoulli loss probability (ignored when burst is set)
  std::optional<GilbertElliott> burst;  ///< burst loss; replaces `loss` when set
  double duplicate = 0;     ///< P(a delivered message is delivered twice), second copy 1 ns later
  double reorder = 0;       ///< P(a message skips delay and jitter, so it overtakes earlier ones)
  double rate_bps = 0;      ///< bandwidth cap [bit/s], 0 = unlimited; messages serialise FIFO
  double late_after_s = 0;  ///< first copy later than send + late_after_s is late [s]; 0 = never

  /// Throws std::invalid_argument naming the field, e.g. "loss must be in [0, 1], got 1.5".
  void validate() const;
};

/// Per-link totals since construction. Identity: sent = dropped + delivered − duplicated.
struct LinkCounters {
  std::uint64_t sent = 0;        ///< messages offered
  std::uint64_t delivered = 0;   ///< copies handed out (a duplicated message counts twice)
  std::uint64_t dropped = 0;     ///< messages lost
  std::uint64_t duplicated = 0;  ///< messages delivered twice (= extra copies)
  std::uint64_t reordered = 0;   ///< messages whose first copy arrives before an earlier offer's
  std::uint64_t late = 0;        ///< messages whose first copy is later than late_after_s
};

/// One link's impairment state. Not thread-safe: one instance per sending side of a link.
///
/// Pipeline per offered message (each stage draws from its own stream, see the constructor):
///  1. loss: Bernoulli(loss), or Gilbert–Elliott (state moves first, then the loss draw in the
///     new state). A dropped message does not occupy the link.
///  2. serialisation, when rate_bps > 0: starts at max(send, previous finish), lasts
///     bits / rate_bps (rounded to the nearest ns); FIFO, so a burst queues up.
///  3. propagation: delivery = finish + max(0, delay + jitter), so never before send (nor
///     before the message finished serialising). A reordered message skips this stage.
///  4. duplication: a second copy at delivery + 1 ns (strictly after, so event-queue order is
///     deterministic; it costs no bandwidth).
/// Offers are expected in non-decreasing send time; "earlier" means offered earlier.
class ImpairedLink {
 public:
  /// Times of the copies to deliver [ns, same clock as send_ns]; only the first `copies`
  /// entries are meaningful.
  struct Decision {
    std::array<std::int64_t, 2> delivery_ns{};
    int copies = 0;          ///< 0 = dropped, 1, or 2 = duplicated
    bool reordered = false;  ///< first copy arrives before a message offered earlier
    bool late = false;       ///< first copy later than send + late_after_s
  };

  /// Validates `config`. Streams are derived from (seed, "link.<name>.<effect>") with effect in
  /// loss, jitter, duplicate, reorder: the same seed and offers give the same decisions, other
  /// names give independent streams. Every enabled effect draws once per offer, dropped or not,
  /// so turning one effect on or off leaves the others' draws unchanged (paired comparisons).
  ImpairedLink(const ImpairmentConfig& config, std::uint64_t seed, std::string_view link_name);

  /// A message of `bytes` bytes offered at send_ns [ns]. Never allocates.
  Decision offer(std::int64_t send_ns, std::size_t bytes) { return offer_bits(send_ns, bytes * 8); }
  /// Same with the size in bits on the wire (e.g. 111 for a CAN frame with 8 data bytes,
  /// including the interframe space).
  Decision offer_bits(std::int64_t send_ns, std::uint64_t bits);

  const LinkCounters& counters() const { return counters_; }
  const ImpairmentConfig& config() const { return config_; }

 private:
  bool lose();
  std::int64_t propagation_ns();

  ImpairmentConfig config_;
  std::int64_t delay_ns_;
  double jitter_ns_;
  double ns_per_bit_;  ///< 0 when unlimited
  std::int64_t late_after_ns_;
  RandomStream loss_rng_, jitter_rng_, duplicate_rng_, reorder_rng_;
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();
  bool bad_ = false;                          ///< Gilbert–Elliott state
  std::int64_t link_free_ns_ = kNever;        ///< when the previous message finished serialising
  std::int64_t latest_delivery_ns_ = kNever;  ///< latest first-copy delivery handed out
  LinkCounters counters_;
};

}  // namespace ncs
