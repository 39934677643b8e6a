#include "ncs/transport/sample_channel.hpp"

#include <stdexcept>

namespace ncs::transport {

void SampleChannel::require_kind(SampleKind kind) const {
  if (kind != this->kind())
    throw std::invalid_argument(std::string("a ") + to_string(this->kind()) +
                                " channel was given a " + to_string(kind) + " sample");
}

}  // namespace ncs::transport
