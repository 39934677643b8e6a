// Fuzz target lcm_messages: one datagram through the receive path of every LCM message type
// (msgs/*.lcm): LcmBus's decode_datagram<Msg>() (the patched lcm-gen decoders), then, for
// the types nodes turn into samples, the translator from_wire() with the built-in
// scenario's sizes. The 8-byte fingerprint picks the type, as on the bus.
//
// Properties: nothing crashes, throws or reads outside the datagram (it is an exact-size
// heap copy); a decoded message re-encodes to a datagram that decodes again to the same
// bytes (a fixed point); a sample from_wire() accepts has the scenario's sizes, finite
// values and k, t >= 0, and for sensor, estimate, actuation and truth re-encodes to exactly
// the datagram it came from.
#include <cmath>
#include <cstring>
#include <ncs/actuation_t.hpp>
#include <ncs/attack_t.hpp>
#include <ncs/control_t.hpp>
#include <ncs/estimate_t.hpp>
#include <ncs/filter_step_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <ncs/residual_t.hpp>
#include <ncs/sensor_t.hpp>
#include <ncs/truth_t.hpp>
#include <string>
#include <vector>

#include "fuzz_check.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/translators.hpp"

namespace {

using ncs::transport::decode_datagram;
using Bytes = std::vector<std::uint8_t>;

struct Sizes {
  int n, m, p;
};

const Sizes& scenario_sizes() {
  static const Sizes sizes = [] {
    const ncs::Scenario s = ncs::default_scenario();
    return Sizes{s.model->n(), s.model->m(), s.model->p()};
  }();
  return sizes;
}

// lcm-gen encodes a std::string through strlen(): one with a NUL inside cannot encode back
// to what was decoded (LcmBus counts that as a publish failure). Nothing re-publishes a
// decoded string, so the fixed-point property is checked for the others.
bool has_nul(const std::string& s) { return s.find('\0') != std::string::npos; }
bool strings_encodable(const ncs::heartbeat_t& m) {
  if (has_nul(m.process)) return false;
  for (const auto& s : m.counter_name)
    if (has_nul(s)) return false;
  return true;
}
bool strings_encodable(const ncs::residual_t& m) {
  for (const auto& s : m.detector)
    if (has_nul(s)) return false;
  return true;
}
bool strings_encodable(const ncs::attack_t& m) { return !has_nul(m.link); }
template <class Msg>
bool strings_encodable(const Msg&) {
  return true;
}

// The encoding of `m`, or an empty vector when the encoder refuses it.
template <class Msg>
Bytes encoded(const Msg& m) {
  const int size = m.getEncodedSize();
  if (size < 0) return {};
  Bytes out(static_cast<std::size_t>(size));
  if (m.encode(out.data(), 0, size) != size) return {};
  return out;
}

// Decoded `bytes` as Msg from an exact-size copy, the way LcmBus hands a datagram over.
template <class Msg>
bool decoded(const Bytes& bytes, Msg& out) {
  const Bytes exact(bytes);
  return decode_datagram(exact.data(), exact.size(), out);
}

template <class Msg>
void check_fixed_point(const Msg& m) {
  if (!strings_encodable(m)) return;
  const Bytes once = encoded(m);
  NCS_FUZZ_CHECK(!once.empty());
  Msg again;
  NCS_FUZZ_CHECK(decoded(once, again));
  NCS_FUZZ_CHECK(encoded(again) == once);
}

bool finite(const ncs::Vector& v) { return v.allFinite(); }

void check_header(const ncs::SampleHeader& h) {
  NCS_FUZZ_CHECK(h.k <= static_cast<std::uint64_t>(INT64_MAX));
  NCS_FUZZ_CHECK(h.t_ns >= 0);
}

// A sample's wire message must re-encode to the datagram it was decoded from.
template <class Msg>
void check_exact(const Msg& wire, const std::uint8_t* data, std::size_t size) {
  const Bytes again = encoded(wire);
  NCS_FUZZ_CHECK(again.size() == size && std::memcmp(again.data(), data, size) == 0);
}

// True when the datagram decoded as some type and, where a translator exists, from_wire()
// accepted it.
bool receive(const std::uint8_t* data, std::size_t size) {
  const Sizes& z = scenario_sizes();
  const Bytes exact(data, data + size);
  std::int64_t sent_ns = 0;

  if (ncs::sensor_t m; decode_datagram(exact.data(), exact.size(), m)) {
    check_fixed_point(m);
    ncs::SensorSample s;
    if (ncs::transport::from_wire(m, z.p, z.m, s, sent_ns)) {
      check_header(s.header);
      NCS_FUZZ_CHECK(s.y.size() == z.p && s.u_applied.size() == z.m);
      NCS_FUZZ_CHECK(finite(s.y) && finite(s.u_applied));
      NCS_FUZZ_CHECK(sent_ns == m.sent_ns);
      check_exact(ncs::transport::to_wire(s, sent_ns), data, size);
      return true;
    }
  }
  if (ncs::estimate_t m; decode_datagram(exact.data(), exact.size(), m)) {
    check_fixed_point(m);
    ncs::EstimateSample s;
    if (ncs::transport::from_wire(m, z.n, s, sent_ns)) {
      check_header(s.header);
      NCS_FUZZ_CHECK(s.x_hat.size() == z.n && finite(s.x_hat));
      check_exact(ncs::transport::to_wire(s, sent_ns), data, size);
      return true;
    }
  }
  if (ncs::actuation_t m; decode_datagram(exact.data(), exact.size(), m)) {
    check_fixed_point(m);
    ncs::ActuationSample s;
    if (ncs::transport::from_wire(m, z.m, s, sent_ns)) {
      check_header(s.header);
      NCS_FUZZ_CHECK(s.u.size() == z.m && finite(s.u));
      check_exact(ncs::transport::to_wire(s, sent_ns), data, size);
      return true;
    }
  }
  if (ncs::truth_t m; decode_datagram(exact.data(), exact.size(), m)) {
    check_fixed_point(m);
    ncs::TruthSample s;
    if (ncs::transport::from_wire(m, z.n, z.m, z.p, s)) {
      check_header(s.header);
      NCS_FUZZ_CHECK(s.x.size() == z.n && s.u_applied.size() == z.m && s.y.size() == z.p);
      NCS_FUZZ_CHECK(finite(s.x) && finite(s.u_applied) && finite(s.y));
      check_exact(ncs::transport::to_wire(s, m.sent_ns), data, size);
      return true;
    }
  }
  if (ncs::filter_step_t m; decode_datagram(exact.data(), exact.size(), m)) {
    check_fixed_point(m);
    ncs::FilterStep s;
    if (ncs::transport::from_wire(m, z.n, s)) {
      check_header(s.header);
      NCS_FUZZ_CHECK(s.x_prior.size() == z.n && s.x_post.size() == z.n);
      NCS_FUZZ_CHECK(finite(s.x_prior) && finite(s.x_post));
      check_fixed_point(ncs::transport::to_wire(s, m.sent_ns));
      return true;
    }
  }
  if (ncs::residual_t m; decode_datagram(exact.data(), exact.size(), m)) {
    check_fixed_point(m);
    ncs::ResidualReport r;
    if (ncs::transport::from_wire(m, z.p, r)) {
      check_header(r.header);
      NCS_FUZZ_CHECK(r.r.size() == 0 || r.r.size() == z.p);
      NCS_FUZZ_CHECK(finite(r.r));
      NCS_FUZZ_CHECK(r.detectors.size() <= ncs::transport::kMaxDetectors);
      for (const auto& d : r.detectors) NCS_FUZZ_CHECK(!d.name.empty());
      check_fixed_point(ncs::transport::to_residual(r, m.sent_ns));
      return true;
    }
  }
  // The control plane and the attacker's report: decoded by the launcher and the nodes.
  if (ncs::heartbeat_t m; decode_datagram(exact.data(), exact.size(), m)) {
    NCS_FUZZ_CHECK(m.ncounters >= 0);
    NCS_FUZZ_CHECK(m.counter_name.size() == static_cast<std::size_t>(m.ncounters));
    NCS_FUZZ_CHECK(m.counter.size() == static_cast<std::size_t>(m.ncounters));
    check_fixed_point(m);
    return true;
  }
  if (ncs::control_t m; decode_datagram(exact.data(), exact.size(), m)) {
    check_fixed_point(m);
    return true;
  }
  if (ncs::attack_t m; decode_datagram(exact.data(), exact.size(), m)) {
    NCS_FUZZ_CHECK(m.ndelta >= 0 && m.delta.size() == static_cast<std::size_t>(m.ndelta));
    check_fixed_point(m);
    return true;
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (receive(data, size)) ++ncs::fuzz::accepted_inputs;
  return 0;
}
