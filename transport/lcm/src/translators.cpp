#include "ncs/transport/translators.hpp"

#include <cmath>

namespace ncs::transport {

namespace {

std::vector<double> to_std(const Vector& v) { return {v.data(), v.data() + v.size()}; }

// Copies a wire array of the expected length; anything else (a length field that lies,
// NaN, ±inf) is malformed.
bool copy_checked(const std::vector<double>& in, int16_t declared, int expected, Vector& out) {
  if (declared != expected || static_cast<int>(in.size()) != expected) return false;
  out.resize(expected);
  for (int i = 0; i < expected; ++i) {
    if (!std::isfinite(in[static_cast<std::size_t>(i)])) return false;
    out(i) = in[static_cast<std::size_t>(i)];
  }
  return true;
}

SampleHeader header_of(std::int64_t k, std::int64_t t_ns, std::int32_t flags) {
  SampleHeader h;
  h.k = static_cast<std::uint64_t>(k);
  h.t_ns = t_ns;
  h.flags = static_cast<std::uint32_t>(flags);
  return h;
}

bool header_ok(std::int64_t k, std::int64_t t_ns) { return k >= 0 && t_ns >= 0; }

}  // namespace

ncs::sensor_t to_sensor(const SampleHeader& h, const Vector& y, const Vector& u,
                        std::int64_t sent) {
  ncs::sensor_t m;
  m.k = static_cast<std::int64_t>(h.k);
  m.t_ns = h.t_ns;
  m.sent_ns = sent;
  m.flags = static_cast<std::int32_t>(h.flags);
  m.ny = static_cast<std::int16_t>(y.size());
  m.y = to_std(y);
  m.nu = static_cast<std::int16_t>(u.size());
  m.u_applied = to_std(u);
  return m;
}

ncs::estimate_t to_estimate(const SampleHeader& h, const Vector& x, std::int64_t sent) {
  ncs::estimate_t m;
  m.k = static_cast<std::int64_t>(h.k);
  m.t_ns = h.t_ns;
  m.sent_ns = sent;
  m.flags = static_cast<std::int32_t>(h.flags);
  m.nx = static_cast<std::int16_t>(x.size());
  m.x_hat = to_std(x);
  return m;
}

ncs::actuation_t to_actuation(const SampleHeader& h, const Vector& u, std::int64_t sent) {
  ncs::actuation_t m;
  m.k = static_cast<std::int64_t>(h.k);
  m.t_ns = h.t_ns;
  m.sent_ns = sent;
  m.flags = static_cast<std::int32_t>(h.flags);
  m.nu = static_cast<std::int16_t>(u.size());
  m.u = to_std(u);
  return m;
}

ncs::truth_t to_truth(const SampleHeader& h, const Vector& x, const Vector& u, std::int64_t sent) {
  ncs::truth_t m;
  m.k = static_cast<std::int64_t>(h.k);
  m.t_ns = h.t_ns;
  m.sent_ns = sent;
  m.nx = static_cast<std::int16_t>(x.size());
  m.x = to_std(x);
  m.nu = static_cast<std::int16_t>(u.size());
  m.u_applied = to_std(u);
  m.flags = static_cast<std::int32_t>(h.flags);
  return m;
}

bool from_wire(const ncs::sensor_t& msg, int p, int m, WireSample& out) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  out.sent_ns = msg.sent_ns;
  return copy_checked(msg.y, msg.ny, p, out.a) && copy_checked(msg.u_applied, msg.nu, m, out.b);
}

bool from_wire(const ncs::estimate_t& msg, int n, WireSample& out) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  out.sent_ns = msg.sent_ns;
  out.b.resize(0);
  return copy_checked(msg.x_hat, msg.nx, n, out.a);
}

bool from_wire(const ncs::actuation_t& msg, int m, WireSample& out) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  out.sent_ns = msg.sent_ns;
  out.b.resize(0);
  return copy_checked(msg.u, msg.nu, m, out.a);
}

bool from_wire(const ncs::truth_t& msg, int n, int m, WireSample& out) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  out.sent_ns = msg.sent_ns;
  return copy_checked(msg.x, msg.nx, n, out.a) && copy_checked(msg.u_applied, msg.nu, m, out.b);
}

ncs::residual_t to_residual(const SampleHeader& h, double z, const std::vector<DetectorState>& d,
                            std::int64_t sent) {
  ncs::residual_t m;
  m.k = static_cast<std::int64_t>(h.k);
  m.t_ns = h.t_ns;
  m.sent_ns = sent;
  m.z = z;
  m.ndet = static_cast<std::int16_t>(d.size());
  for (const auto& s : d) {
    m.detector.push_back(s.name);
    m.statistic.push_back(s.statistic);
    m.threshold.push_back(s.threshold);
    m.alarm.push_back(s.alarm);
  }
  return m;
}

}  // namespace ncs::transport
