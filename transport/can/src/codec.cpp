#include "ncs/can/codec.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "ncs/can/crc8.hpp"
#include "ncs/core/sample_clock.hpp"

namespace ncs::can {

using transport::SampleKind;

namespace {

void put_u16(Frame& f, std::size_t at, std::uint16_t v) {
  f.data[at] = static_cast<std::uint8_t>(v & 0xFF);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
std::uint16_t get_u16(const Frame& f, std::size_t at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
void put_f32(Frame& f, std::size_t at, float v) {
  const auto bits = std::bit_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i)
    f.data[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(bits >> (8 * i));
}
float get_f32(const Frame& f, std::size_t at) {
  std::uint32_t bits = 0;
  for (int i = 0; i < 4; ++i)
    bits |= static_cast<std::uint32_t>(f.data[at + static_cast<std::size_t>(i)]) << (8 * i);
  return std::bit_cast<float>(bits);
}

bool protected_with(const LinkLayout& layout, CanProtection p) {
  return layout.config().protection == p;
}

std::optional<AesCmac> make_cmac(const LinkLayout& layout, const std::optional<AesKey>& key) {
  if (!protected_with(layout, CanProtection::kSecoc)) return std::nullopt;
  if (!key) throw std::invalid_argument("CAN link with protection secoc needs a key");
  return AesCmac(*key);
}

}  // namespace

std::int16_t encode_int16(double value, double scale, bool& saturated) {
  saturated = false;
  if (std::isnan(value)) return kInt16Nan;
  const double raw = std::nearbyint(value / scale);
  if (!(raw <= kInt16Max && raw >= -kInt16Max)) {  // also catches ±inf
    saturated = true;
    return raw > 0 ? kInt16Max : static_cast<std::int16_t>(-kInt16Max);
  }
  return static_cast<std::int16_t>(raw);
}

double decode_int16(std::int16_t raw, double scale) {
  if (raw == kInt16Nan) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(raw) * scale;
}

std::int64_t reconstruct_k(std::uint8_t seq, std::int64_t reference) {
  if (reference < 0) return seq;
  const auto delta = static_cast<std::int8_t>(static_cast<std::uint8_t>(seq - (reference & 0xFF)));
  std::int64_t k = reference + delta;
  if (k < 0) k += 256;  // k is never negative: near the start, the only candidate is ahead
  return k;
}

int resync_candidates(std::uint8_t seq, std::int64_t last, std::int64_t latest, int max_count,
                      std::int64_t* out) {
  if (latest < 0) return 0;
  // The newest k <= latest with low bits seq, then 256 back each step.
  std::int64_t k = latest - ((latest - seq) & 0xFF);
  int count = 0;
  for (; count < max_count && k > last && k >= 0; k -= 256) out[count++] = k;
  return count;
}

const char* to_string(FrameVerdict verdict) {
  switch (verdict) {
    case FrameVerdict::kPartial:
      return "partial";
    case FrameVerdict::kSample:
      return "sample";
    case FrameVerdict::kUnknownId:
      return "unknown_id";
    case FrameVerdict::kWrongLength:
      return "wrong_length";
    case FrameVerdict::kBadCrc:
      return "bad_crc";
    case FrameVerdict::kRepeated:
      return "repeated";
    case FrameVerdict::kAuthFailed:
      return "auth_failures";
    case FrameVerdict::kNotFresh:
      return "not_fresh";
    case FrameVerdict::kMalformed:
      return "malformed";
  }
  return "?";
}

LinkLayout::LinkLayout(const CanLinkConfig& config, SampleKind kind, transport::SampleShape shape)
    : config_(config), kind_(kind) {
  switch (kind) {
    case SampleKind::kSensor:
      elements_a_ = shape.p;
      elements_b_ = shape.m;
      break;
    case SampleKind::kEstimate:
      elements_a_ = shape.n;
      elements_b_ = 0;
      break;
    case SampleKind::kActuation:
      elements_a_ = shape.m;
      elements_b_ = 0;
      break;
  }
  if (elements() < 1) throw std::invalid_argument("CAN link: a sample with no elements");
  frames_ = config.fd ? (elements() + kFdElementsPerFrame - 1) / kFdElementsPerFrame
                      : (elements() + 1 + 1) / 2;  // flags take the first slot
  if (frames_ > kIdsPerLink) {
    throw std::invalid_argument(
        fmt::format("CAN link: {} signals need {} frames, more than the {} ids of a link{}",
                    elements(), frames_, kIdsPerLink, config.fd ? "" : " (use fd = true)"));
  }
  if (config.base_id + kIdsPerLink - 1 > kMaxStandardId)
    throw std::invalid_argument(
        fmt::format("CAN link: base id 0x{:X} leaves no room for 16 ids", config.base_id));
  if (!config.fd && !(config.scale > 0.0))
    throw std::invalid_argument("CAN link: scale must be > 0");
}

std::uint8_t LinkLayout::length(int frame) const {
  if (!config_.fd) return 8;
  return fd_length_for(8 + 4 * static_cast<std::size_t>(element_count(frame)));
}

int LinkLayout::first_element(int frame) const {
  if (config_.fd) return frame * kFdElementsPerFrame;
  return frame == 0 ? 0 : 2 * frame - 1;
}

int LinkLayout::element_count(int frame) const {
  const int capacity = config_.fd ? kFdElementsPerFrame : (frame == 0 ? 1 : 2);
  return std::max(0, std::min(capacity, elements() - first_element(frame)));
}

std::vector<std::uint8_t> secoc_authenticated_data(std::uint16_t data_id, const Frame& frame,
                                                   std::uint64_t freshness) {
  std::vector<std::uint8_t> out;
  out.reserve(2 + frame.len + 8);
  out.push_back(static_cast<std::uint8_t>(data_id >> 8));
  out.push_back(static_cast<std::uint8_t>(data_id & 0xFF));
  for (std::size_t i = kHeaderBytes; i < frame.len; ++i) out.push_back(frame.data[i]);
  for (int i = 7; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(freshness >> (8 * i)));
  return out;
}

std::uint8_t e2e_crc(std::uint16_t data_id, const Frame& frame) {
  const std::uint8_t id_bytes[2] = {static_cast<std::uint8_t>(data_id & 0xFF),
                                    static_cast<std::uint8_t>(data_id >> 8)};
  std::uint8_t crc = crc8_sae_j1850(id_bytes);
  crc = crc8_sae_j1850_update(crc, {frame.data.data(), 1});
  if (frame.len > 2) crc = crc8_sae_j1850_update(crc, {frame.data.data() + 2, frame.len - 2u});
  return crc;
}

Encoder::Encoder(LinkLayout layout, std::optional<AesKey> key)
    : layout_(std::move(layout)), cmac_(make_cmac(layout_, key)) {}

std::uint64_t Encoder::sample_bits() const {
  std::uint64_t bits = 0;
  for (int f = 0; f < layout_.frames(); ++f)
    bits += frame_bits(layout_.length(f), layout_.config().fd, Stuffing::kWorstCase);
  return bits;
}

std::vector<Frame> Encoder::encode(const transport::LinkSample& sample) {
  if (transport::kind_of(sample) != layout_.kind())
    throw std::invalid_argument("CAN encode: sample of another link kind");
  const auto vectors = transport::vectors_of(sample);
  const Vector& first_vector = *vectors.first;
  const Vector no_second;
  const Vector& second_vector = vectors.second ? *vectors.second : no_second;
  if (first_vector.size() != layout_.elements_a() || second_vector.size() != layout_.elements_b()) {
    throw std::invalid_argument(
        fmt::format("CAN encode: sample has {}+{} values, link expects {}+{}", first_vector.size(),
                    second_vector.size(), layout_.elements_a(), layout_.elements_b()));
  }
  const SampleHeader& header = transport::header_of(sample);
  const auto element = [&](int i) {
    return i < layout_.elements_a() ? first_vector(i) : second_vector(i - layout_.elements_a());
  };
  const auto& cfg = layout_.config();
  std::vector<Frame> frames(static_cast<std::size_t>(layout_.frames()));
  for (int f = 0; f < layout_.frames(); ++f) {
    Frame& fr = frames[static_cast<std::size_t>(f)];
    fr.id = layout_.id(f);
    fr.fd = cfg.fd;
    fr.len = layout_.length(f);
    fr.data[0] = static_cast<std::uint8_t>(header.k & 0xFF);
    const int first = layout_.first_element(f), count = layout_.element_count(f);
    if (cfg.fd) {
      put_u16(fr, 4, static_cast<std::uint16_t>(header.flags));
      for (int i = 0; i < count; ++i)
        put_f32(fr, 8 + 4 * static_cast<std::size_t>(i), static_cast<float>(element(first + i)));
    } else {
      std::size_t at = 4;
      int slots = 2;
      if (f == 0) {
        put_u16(fr, 4, static_cast<std::uint16_t>(header.flags));
        at = 6;
        slots = 1;
      }
      for (int i = 0; i < slots; ++i) {
        bool saturated = false;
        const std::int16_t raw = i < count ? encode_int16(element(first + i), cfg.scale, saturated)
                                           : kInt16Nan;  // padding
        if (saturated) ++saturated_;
        put_u16(fr, at + 2 * static_cast<std::size_t>(i), static_cast<std::uint16_t>(raw));
      }
    }
    if (cfg.protection == CanProtection::kE2e) {
      fr.data[1] = e2e_crc(layout_.data_id(f), fr);
    } else if (cfg.protection == CanProtection::kSecoc) {
      const auto tag = cmac_->tag(secoc_authenticated_data(layout_.data_id(f), fr, header.k));
      std::memcpy(&fr.data[1], tag.data(), kMacBytes);  // SecOC truncation keeps the MSBs
    }
  }
  return frames;
}

Decoder::Decoder(LinkLayout layout, std::int64_t period_ns, std::optional<AesKey> key)
    : layout_(std::move(layout)),
      period_ns_(period_ns),
      cmac_(make_cmac(layout_, key)),
      last_k_per_id_(static_cast<std::size_t>(layout_.frames()), -1),
      values_(static_cast<std::size_t>(layout_.elements())) {
  sample_.sample = transport::empty_sample(layout_.kind());
  const auto vectors = transport::vectors_of(sample_.sample);
  vectors.first->resize(layout_.elements_a());
  if (vectors.second) vectors.second->resize(layout_.elements_b());
}

bool Decoder::authentic(const Frame& frame, int index, std::int64_t freshness) {
  const auto tag = cmac_->tag(secoc_authenticated_data(layout_.data_id(index), frame,
                                                       static_cast<std::uint64_t>(freshness)));
  // Not secret-dependent timing that matters here, but compare without early exit anyway.
  std::uint8_t diff = 0;
  for (std::size_t i = 0; i < kMacBytes; ++i)
    diff = static_cast<std::uint8_t>(diff | (tag[i] ^ frame.data[1 + i]));
  return diff == 0;
}

std::int64_t Decoder::authentic_freshness(const Frame& frame, int index, std::int64_t nearest,
                                          std::int64_t last_here,
                                          std::optional<std::int64_t> now_ns) {
  if (authentic(frame, index, nearest)) return nearest;
  // Resync (AUTOSAR receiver-side freshness management): after 127 or more lost samples the
  // nearest value is 256·j short. The genuine counter is no later than the receiver's clock
  // allows, so only the values up to that bound are tried, newest first, and at most
  // kMaxResyncCandidates: the forgery chance of a frame stays (1 + tried) · 2^-24.
  if (!now_ns || period_ns_ <= 0) return -1;
  const std::int64_t latest =
      (*now_ns <= 0 ? 0 : *now_ns / period_ns_) + static_cast<std::int64_t>(kSampleClockSlack);
  std::int64_t candidates[kMaxResyncCandidates];
  const int count =
      resync_candidates(frame.data[0], last_here, latest, kMaxResyncCandidates, candidates);
  for (int i = 0; i < count; ++i) {
    if (candidates[i] == nearest) continue;  // already refused
    ++resync_attempts_;
    if (authentic(frame, index, candidates[i])) {
      ++resyncs_;
      return candidates[i];
    }
  }
  return -1;
}

FrameVerdict Decoder::accept(const Frame& frame, std::optional<std::int64_t> now_ns) {
  const auto& cfg = layout_.config();
  if (frame.id < cfg.base_id ||
      frame.id >= cfg.base_id + static_cast<std::uint32_t>(layout_.frames()))
    return FrameVerdict::kUnknownId;
  const int index = static_cast<int>(frame.id - cfg.base_id);
  const auto slot = static_cast<std::size_t>(index);
  if (frame.fd != cfg.fd || frame.len != layout_.length(index)) return FrameVerdict::kWrongLength;

  const std::int64_t last_here = last_k_per_id_[slot];
  std::int64_t k = reconstruct_k(frame.data[0], last_here >= 0 ? last_here : last_k_);
  switch (cfg.protection) {
    case CanProtection::kNone:
      if (frame.data[1] != 0 || frame.data[2] != 0 || frame.data[3] != 0)
        return FrameVerdict::kMalformed;
      break;
    case CanProtection::kE2e:
      if (frame.data[2] != 0 || frame.data[3] != 0) return FrameVerdict::kMalformed;
      if (e2e_crc(layout_.data_id(index), frame) != frame.data[1]) return FrameVerdict::kBadCrc;
      if (k <= last_here) return FrameVerdict::kRepeated;
      break;
    case CanProtection::kSecoc:
      k = authentic_freshness(frame, index, k, last_here, now_ns);
      if (k < 0) return FrameVerdict::kAuthFailed;
      if (k <= last_here) return FrameVerdict::kNotFresh;
      break;
  }

  // Layout checks: reserved bytes zero, unused slots padded as the encoder pads them.
  const int first = layout_.first_element(index), count = layout_.element_count(index);
  double decoded[kFdElementsPerFrame];
  std::uint32_t flags = 0;
  if (cfg.fd) {
    flags = get_u16(frame, 4);
    if (frame.data[6] != 0 || frame.data[7] != 0) return FrameVerdict::kMalformed;
    for (std::size_t i = 8 + 4 * static_cast<std::size_t>(count); i < frame.len; ++i)
      if (frame.data[i] != 0) return FrameVerdict::kMalformed;
    for (int i = 0; i < count; ++i)
      decoded[i] = get_f32(frame, 8 + 4 * static_cast<std::size_t>(i));
  } else {
    std::size_t at = 4;
    int slots = 2;
    if (index == 0) {
      flags = get_u16(frame, 4);
      at = 6;
      slots = 1;
    }
    for (int i = 0; i < slots; ++i) {
      const auto raw =
          static_cast<std::int16_t>(get_u16(frame, at + 2 * static_cast<std::size_t>(i)));
      if (i >= count) {
        if (raw != kInt16Nan) return FrameVerdict::kMalformed;
        continue;
      }
      decoded[i] = decode_int16(raw, cfg.scale);
    }
  }

  // Accepted: the receiver's counters move on.
  last_k_per_id_[slot] = std::max(last_here, k);
  last_k_ = k;
  const std::uint32_t bit = 1u << index;
  if (assembling_k_ != k || (received_mask_ & bit) != 0) {
    if (received_mask_ != 0) ++incomplete_;
    assembling_k_ = k;
    received_mask_ = 0;
  }
  for (int i = 0; i < count; ++i) values_[static_cast<std::size_t>(first + i)] = decoded[i];
  if (index == 0) flags_ = flags;
  received_mask_ |= bit;
  if (received_mask_ != (1u << layout_.frames()) - 1u) return FrameVerdict::kPartial;

  received_mask_ = 0;
  assembling_k_ = -1;
  for (const double v : values_)
    if (!std::isfinite(v)) return FrameVerdict::kMalformed;
  SampleHeader& header = transport::header_of(sample_.sample);
  header.k = static_cast<std::uint64_t>(k);
  header.t_ns = k * period_ns_;
  header.flags = flags_;
  sample_.sent_ns = 0;
  const auto vectors = transport::vectors_of(sample_.sample);
  for (int i = 0; i < layout_.elements_a(); ++i)
    (*vectors.first)(i) = values_[static_cast<std::size_t>(i)];
  for (int i = 0; i < layout_.elements_b(); ++i)
    (*vectors.second)(i) = values_[static_cast<std::size_t>(layout_.elements_a() + i)];
  return FrameVerdict::kSample;
}

}  // namespace ncs::can
