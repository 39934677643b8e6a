#include "ncs/transport/sample_channel.hpp"

#include <stdexcept>

namespace ncs::transport {

namespace {
const char* name_of(SampleKind kind) {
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
}  // namespace

void SampleChannel::require_kind(SampleKind kind) const {
  if (kind != this->kind())
    throw std::invalid_argument(std::string("a ") + name_of(this->kind()) +
                                " channel was given a " + name_of(kind) + " sample");
}

}  // namespace ncs::transport
