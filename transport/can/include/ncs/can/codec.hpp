// The CAN wire format of the loop links, in one place (docs/can.md, msgs/ncs.dbc):
// typed samples <-> frames, with the link's protection (none, E2E, SecOC) and the receiver's
// checks (length, id, CRC, MAC, freshness) and reassembly of multi-frame samples.
//
// Every frame: byte 0 SEQ = k mod 256 (sample index low bits, E2E alive counter, SecOC
// truncated freshness), bytes 1..3 AUTH (e2e: CRC-8 in byte 1; secoc: 24-bit MAC; else 0),
// then the signals, little-endian. Element list of a sample: y then u_applied (sensor), x̂
// (estimate), u (actuation).
//  classic (8 bytes): frame 0 = flags (uint16) + e0 (int16); frame i >= 1 = e(2i-1), e(2i).
//  FD: frame j = flags (uint16), 2 reserved bytes, up to 14 float32 e(14j)..; length rounded up
//      to a valid FD length. int16 signals are value / scale, saturated to ±32767; -32768 is NaN.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ncs/can/bit_timing.hpp"
#include "ncs/can/frame.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/transport/aes_cmac.hpp"
#include "ncs/transport/sample_channel.hpp"

namespace ncs::can {

// SecOC's MAC is the one AES-128-CMAC the control plane uses too.
using ::ncs::transport::AesCmac;
using ::ncs::transport::AesKey;
using ::ncs::transport::CmacTag;
using ::ncs::transport::parse_key_text;
using ::ncs::transport::read_key_file;

inline constexpr int kIdsPerLink = 16;             ///< a link owns base_id .. base_id + 15
inline constexpr std::int16_t kInt16Nan = -32768;  ///< the reserved raw value for NaN
inline constexpr std::int16_t kInt16Max = 32767;   ///< saturation limit (and -32767)
inline constexpr int kFdElementsPerFrame = 14;
inline constexpr std::size_t kHeaderBytes = 4;  ///< SEQ + AUTH
inline constexpr std::size_t kMacBytes = 3;     ///< SecOC truncated MAC [bytes]

/// Scaled int16 signal: round(value / scale), saturated to ±32767, NaN -> -32768.
/// `saturated` is set when the value did not fit (±inf included).
std::int16_t encode_int16(double value, double scale, bool& saturated);
double decode_int16(std::int16_t raw, double scale);

/// Sample index from its low 8 bits: the k nearest to `reference` (-1: none seen, k = seq).
std::int64_t reconstruct_k(std::uint8_t seq, std::int64_t reference);

/// SecOC freshness resync: extra full-counter candidates a receiver tries after an outage, at
/// most this many per frame. Each costs 2^-24 forgery probability (docs/can.md).
inline constexpr int kMaxResyncCandidates = 16;

/// The resync candidates of a frame with low 8 bits `seq`: every k with those low bits in
/// (last, latest], newest first, at most `max_count`; `latest` is the receiver's clock bound
/// (no sender has made a later sample). Fills `out`, returns how many.
int resync_candidates(std::uint8_t seq, std::int64_t last, std::int64_t latest, int max_count,
                      std::int64_t* out);

/// What the receiver made of one frame.
enum class FrameVerdict {
  kPartial,      ///< accepted, the sample needs more frames
  kSample,       ///< accepted, a sample is complete (see Decoder::sample())
  kUnknownId,    ///< id in the link's block but not used by its shape
  kWrongLength,  ///< wrong data length, or classic vs FD mismatch
  kBadCrc,       ///< e2e: CRC mismatch
  kRepeated,     ///< e2e: alive counter did not advance on this id
  kAuthFailed,   ///< secoc: MAC mismatch
  kNotFresh,     ///< secoc: authentic, but freshness not newer than the last accepted
  kMalformed,    ///< reserved bits set, bad padding, NaN in a completed sample
};
const char* to_string(FrameVerdict verdict);

/// The layout of one link: which ids, how many elements, what protection.
class LinkLayout {
 public:
  LinkLayout(const CanLinkConfig& config, transport::SampleKind kind, transport::SampleShape shape);

  [[nodiscard]] int elements_a() const { return elements_a_; }
  [[nodiscard]] int elements_b() const { return elements_b_; }
  [[nodiscard]] int elements() const { return elements_a_ + elements_b_; }
  [[nodiscard]] int frames() const { return frames_; }
  [[nodiscard]] std::uint32_t id(int frame) const {
    return config_.base_id + static_cast<std::uint32_t>(frame);
  }
  [[nodiscard]] std::uint16_t data_id(int frame) const {
    return static_cast<std::uint16_t>(config_.data_id + static_cast<std::uint32_t>(frame));
  }
  /// Data bytes of frame `frame` (8 for classic).
  [[nodiscard]] std::uint8_t length(int frame) const;
  /// Elements carried by frame `frame`: [first, first + count).
  [[nodiscard]] int first_element(int frame) const;
  [[nodiscard]] int element_count(int frame) const;
  [[nodiscard]] const CanLinkConfig& config() const { return config_; }
  [[nodiscard]] transport::SampleKind kind() const { return kind_; }

 private:
  CanLinkConfig config_;
  transport::SampleKind kind_;
  int elements_a_, elements_b_, frames_;
};

/// Encodes samples of one link; keeps no state but the MAC context.
class Encoder {
 public:
  /// `key` is required for protection = secoc.
  Encoder(LinkLayout layout, std::optional<AesKey> key);
  /// The frames of `sample` (sizes must match the layout: std::invalid_argument otherwise).
  /// Adds to saturated() for every int16 signal that did not fit.
  std::vector<Frame> encode(const transport::LinkSample& sample);
  /// Bits all frames of a sample occupy on the wire, worst-case stuffing [bit times].
  [[nodiscard]] std::uint64_t sample_bits() const;
  [[nodiscard]] std::uint64_t saturated() const { return saturated_; }
  [[nodiscard]] const LinkLayout& layout() const { return layout_; }

 private:
  LinkLayout layout_;
  std::optional<AesCmac> cmac_;
  std::uint64_t saturated_ = 0;
};

/// Receives the frames of one link, checks them and reassembles samples.
class Decoder {
 public:
  /// `period_ns` rebuilds header.t_ns = k * period_ns [ns]; `key` for secoc.
  Decoder(LinkLayout layout, std::int64_t period_ns, std::optional<AesKey> key);
  /// `now_ns` [ns]: an upper bound on the plant time (now - t0, or any earlier t0), so no
  /// genuine sample is later than now_ns / period + kSampleClockSlack. Given, a secoc link
  /// whose nearest freshness candidate fails the MAC tries the resync candidates up to that
  /// bound, so it recovers after an outage of any length; without it, no resync.
  FrameVerdict accept(const Frame& frame, std::optional<std::int64_t> now_ns = std::nullopt);
  /// The sample completed by the last kSample verdict (sent_ns is 0: CAN does not carry it).
  [[nodiscard]] const transport::LinkMessage& sample() const { return sample_; }
  /// Samples abandoned because a frame of a newer sample arrived first.
  [[nodiscard]] std::uint64_t incomplete() const { return incomplete_; }
  /// Secoc frames accepted under a counter found by resync (after an outage of >= 127 samples).
  [[nodiscard]] std::uint64_t resyncs() const { return resyncs_; }
  /// Resync candidates whose MAC was checked beyond the nearest one: each one a 2^-24 chance
  /// for a forged frame, so P(some forgery passed) <= (MACs checked) * 2^-24.
  [[nodiscard]] std::uint64_t resync_attempts() const { return resync_attempts_; }
  [[nodiscard]] const LinkLayout& layout() const { return layout_; }

 private:
  bool authentic(const Frame& frame, int index, std::int64_t freshness);
  /// The secoc freshness of `frame`: the nearest candidate, else a resync candidate, whose MAC
  /// matches; -1 when none does.
  std::int64_t authentic_freshness(const Frame& frame, int index, std::int64_t nearest,
                                   std::int64_t last_here, std::optional<std::int64_t> now_ns);

  LinkLayout layout_;
  std::int64_t period_ns_;
  std::optional<AesCmac> cmac_;
  std::int64_t last_k_ = -1;                 // last accepted frame's k on the link
  std::vector<std::int64_t> last_k_per_id_;  // the full freshness counter, per id
  // Reassembly of one sample at a time: frames of a sample are sent back to back.
  std::int64_t assembling_k_ = -1;
  std::uint32_t received_mask_ = 0;
  std::uint32_t flags_ = 0;
  std::vector<double> values_;
  std::uint64_t incomplete_ = 0;
  std::uint64_t resyncs_ = 0;
  std::uint64_t resync_attempts_ = 0;
  transport::LinkMessage sample_;
};

/// The secured-PDU input of the MAC: data id (big-endian), the frame without SEQ and AUTH,
/// and the full 64-bit freshness value (big-endian).
std::vector<std::uint8_t> secoc_authenticated_data(std::uint16_t data_id, const Frame& frame,
                                                   std::uint64_t freshness);
/// E2E CRC-8 over data id (low byte, high byte) then every byte but the CRC byte (byte 1).
std::uint8_t e2e_crc(std::uint16_t data_id, const Frame& frame);

}  // namespace ncs::can
