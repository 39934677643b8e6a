// What a loop link carries: one of the typed samples of core/samples.hpp (never a wire
// type; each transport translates to its own) and the time it entered its link.
#pragma once

#include <cstdint>
#include <type_traits>
#include <variant>

#include "ncs/core/samples.hpp"

namespace ncs::transport {

/// What a link carries: sensor = SensorSample, estimate = EstimateSample, actuation =
/// ActuationSample.
enum class SampleKind { kSensor, kEstimate, kActuation };

/// "sensor", "estimate", "actuation": the link names of the scenario.
constexpr const char* to_string(SampleKind kind) {
  switch (kind) {
    case SampleKind::kSensor:
      return "sensor";
    case SampleKind::kEstimate:
      return "estimate";
    case SampleKind::kActuation:
      return "actuation";
  }
  return "?";
}

/// A sample of any link kind; its alternative is the link's SampleKind (same order).
using LinkSample = std::variant<SensorSample, EstimateSample, ActuationSample>;

/// A sample as it travels one link.
struct LinkMessage {
  LinkSample sample;
  std::int64_t sent_ns = 0;  ///< CLOCK_MONOTONIC when it entered its link [ns] (0: not carried)
};

/// The kind of link that carries sample type S.
template <class S>
inline constexpr SampleKind kind_of_v =
    std::is_same_v<S, SensorSample>     ? SampleKind::kSensor
    : std::is_same_v<S, EstimateSample> ? SampleKind::kEstimate
                                        : SampleKind::kActuation;
static_assert(
    std::is_same_v<
        std::variant_alternative_t<static_cast<std::size_t>(kind_of_v<EstimateSample>), LinkSample>,
        EstimateSample>);

inline SampleKind kind_of(const LinkSample& s) { return static_cast<SampleKind>(s.index()); }
inline const SampleHeader& header_of(const LinkSample& s) {
  return std::visit([](const auto& v) -> const SampleHeader& { return v.header; }, s);
}
inline SampleHeader& header_of(LinkSample& s) {
  return std::visit([](auto& v) -> SampleHeader& { return v.header; }, s);
}

/// An empty sample of `kind`, for a decoder to fill.
inline LinkSample empty_sample(SampleKind kind) {
  switch (kind) {
    case SampleKind::kSensor:
      return SensorSample{};
    case SampleKind::kEstimate:
      return EstimateSample{};
    case SampleKind::kActuation:
      break;
  }
  return ActuationSample{};
}

/// The sample's vectors in wire order (sensor: y then u_applied; estimate: x̂; actuation: u),
/// for codecs that lay out a flat element list (CAN). `second` is null for one-vector kinds.
struct SampleVectors {
  Vector* first = nullptr;
  Vector* second = nullptr;
};
inline SampleVectors vectors_of(LinkSample& s) {
  if (auto* v = std::get_if<SensorSample>(&s)) return {&v->y, &v->u_applied};
  if (auto* v = std::get_if<EstimateSample>(&s)) return {&v->x_hat, nullptr};
  return {&std::get<ActuationSample>(s).u, nullptr};
}
struct ConstSampleVectors {
  const Vector* first = nullptr;
  const Vector* second = nullptr;
};
inline ConstSampleVectors vectors_of(const LinkSample& s) {
  auto v = vectors_of(const_cast<LinkSample&>(s));  // same layout; nothing is written
  return {v.first, v.second};
}

}  // namespace ncs::transport
