// Fuzz target dds_sample: a DDS sample's serialized payload through what a loop link's
// reader does with it: Cyclone's normalize and read (dds_wire.hpp), then the project's
// check and conversion into a LinkMessage (ncs::dds::sample_from_dds, what
// DdsSampleChannel runs on every sample it takes) with the built-in scenario's sizes.
//
// Input: byte 0 picks the topic type (sensor, estimate, actuation), the rest is the payload
// as in an RTPS DATA submessage (encapsulation header, then the XCDR1 data; XCDR2 is left
// out, see dds_wire.hpp).
//
// Properties: nothing crashes or leaks; sample_from_dds accepts exactly the samples with
// k >= 0, t_ns >= 0, sequences of the scenario's lengths and finite elements (judged here
// from the struct, independently), and what it accepts is the struct's content bit for bit;
// Cyclone's writer and reader round-trip the struct to the same verdict.
#include <cmath>
#include <cstring>

#include "dds_wire.hpp"
#include "fuzz_check.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/dds/sample_channel.hpp"

namespace {

using ncs::transport::SampleKind;
using ncs::transport::SampleShape;

const SampleShape& scenario_shape() {
  static const SampleShape shape = [] {
    const ncs::Scenario s = ncs::default_scenario();
    return SampleShape{s.model->n(), s.model->m(), s.model->p()};
  }();
  return shape;
}

// The oracle's view of one sequence: the expected length, every element finite.
bool sequence_ok(const dds_sequence_double& seq, int expected) {
  if (seq._length != static_cast<std::uint32_t>(expected)) return false;
  for (std::uint32_t i = 0; i < seq._length; ++i)
    if (!std::isfinite(seq._buffer[i])) return false;
  return true;
}

bool same_bits(const dds_sequence_double& seq, const ncs::Vector& v) {
  if (static_cast<std::uint32_t>(v.size()) != seq._length) return false;
  return seq._length == 0 || std::memcmp(seq._buffer, v.data(), sizeof(double) * seq._length) == 0;
}

template <class Idl>
bool header_ok(const Idl& m) {
  return m.k >= 0 && m.t_ns >= 0;
}

template <class Idl>
void check_header(const Idl& m, const ncs::transport::LinkMessage& msg) {
  const ncs::SampleHeader& h = ncs::transport::header_of(msg.sample);
  NCS_FUZZ_CHECK(h.k == static_cast<std::uint64_t>(m.k) && h.t_ns == m.t_ns);
  NCS_FUZZ_CHECK(h.flags == m.flags && msg.sent_ns == m.sent_ns);
}

// Whether sample_from_dds must accept `sample`, and that what it accepted is the struct.
bool expected_and_checked(SampleKind kind, const void* sample, bool accepted,
                          const ncs::transport::LinkMessage& msg) {
  const SampleShape& shape = scenario_shape();
  switch (kind) {
    case SampleKind::kSensor: {
      const auto& m = *static_cast<const ncs_dds_SensorSample*>(sample);
      const bool ok =
          header_ok(m) && sequence_ok(m.y, shape.p) && sequence_ok(m.u_applied, shape.m);
      if (accepted) {
        check_header(m, msg);
        const auto& s = std::get<ncs::SensorSample>(msg.sample);
        NCS_FUZZ_CHECK(same_bits(m.y, s.y) && same_bits(m.u_applied, s.u_applied));
      }
      return ok;
    }
    case SampleKind::kEstimate: {
      const auto& m = *static_cast<const ncs_dds_EstimateSample*>(sample);
      const bool ok = header_ok(m) && sequence_ok(m.x_hat, shape.n);
      if (accepted) {
        check_header(m, msg);
        NCS_FUZZ_CHECK(same_bits(m.x_hat, std::get<ncs::EstimateSample>(msg.sample).x_hat));
      }
      return ok;
    }
    case SampleKind::kActuation:
      break;
  }
  const auto& m = *static_cast<const ncs_dds_ActuationSample*>(sample);
  const bool ok = header_ok(m) && sequence_ok(m.u, shape.m);
  if (accepted) {
    check_header(m, msg);
    NCS_FUZZ_CHECK(same_bits(m.u, std::get<ncs::ActuationSample>(msg.sample).u));
  }
  return ok;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const auto kind = static_cast<SampleKind>(data[0] % 3);
  ncs::fuzz::DdsSample sample(ncs::fuzz::dds_descriptor(kind));
  if (!ncs::fuzz::dds_deserialize(data + 1, size - 1, sample)) return 0;  // Cyclone drops it

  // The channel reuses its LinkMessage buffers, possibly of another kind: so does this.
  static ncs::transport::LinkMessage message;
  const bool accepted = ncs::dds::sample_from_dds(kind, scenario_shape(), sample.data, message);
  NCS_FUZZ_CHECK(accepted == expected_and_checked(kind, sample.data, accepted, message));

  // What Cyclone read, written again by Cyclone's writer, reads back to the same verdict.
  {
    const std::vector<std::uint8_t> again = ncs::fuzz::dds_serialize(sample, 1);
    ncs::fuzz::DdsSample reread(ncs::fuzz::dds_descriptor(kind));
    NCS_FUZZ_CHECK(ncs::fuzz::dds_deserialize(again.data(), again.size(), reread));
    ncs::transport::LinkMessage second;
    NCS_FUZZ_CHECK(ncs::dds::sample_from_dds(kind, scenario_shape(), reread.data, second) ==
                   accepted);
  }
  if (accepted) ++ncs::fuzz::accepted_inputs;
  return 0;
}
