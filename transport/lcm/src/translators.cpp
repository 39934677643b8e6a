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

ncs::sensor_t to_wire(const SensorSample& s, std::int64_t sent) {
  const auto& h = s.header;
  const auto& y = s.y;
  const auto& u = s.u_applied;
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

ncs::estimate_t to_wire(const EstimateSample& s, std::int64_t sent) {
  const auto& h = s.header;
  const auto& x = s.x_hat;
  ncs::estimate_t m;
  m.k = static_cast<std::int64_t>(h.k);
  m.t_ns = h.t_ns;
  m.sent_ns = sent;
  m.flags = static_cast<std::int32_t>(h.flags);
  m.nx = static_cast<std::int16_t>(x.size());
  m.x_hat = to_std(x);
  return m;
}

ncs::actuation_t to_wire(const ActuationSample& s, std::int64_t sent) {
  const auto& h = s.header;
  const auto& u = s.u;
  ncs::actuation_t m;
  m.k = static_cast<std::int64_t>(h.k);
  m.t_ns = h.t_ns;
  m.sent_ns = sent;
  m.flags = static_cast<std::int32_t>(h.flags);
  m.nu = static_cast<std::int16_t>(u.size());
  m.u = to_std(u);
  return m;
}

ncs::truth_t to_wire(const TruthSample& t, std::int64_t sent) {
  ncs::truth_t m;
  m.k = static_cast<std::int64_t>(t.header.k);
  m.t_ns = t.header.t_ns;
  m.sent_ns = sent;
  m.nx = static_cast<std::int16_t>(t.x.size());
  m.x = to_std(t.x);
  m.nu = static_cast<std::int16_t>(t.u_applied.size());
  m.u_applied = to_std(t.u_applied);
  m.flags = static_cast<std::int32_t>(t.header.flags);
  m.ny = static_cast<std::int16_t>(t.y.size());
  m.y = to_std(t.y);
  return m;
}

bool from_wire(const ncs::sensor_t& msg, int p, int m, SensorSample& out, std::int64_t& sent) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  sent = msg.sent_ns;
  return copy_checked(msg.y, msg.ny, p, out.y) &&
         copy_checked(msg.u_applied, msg.nu, m, out.u_applied);
}

bool from_wire(const ncs::estimate_t& msg, int n, EstimateSample& out, std::int64_t& sent) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  sent = msg.sent_ns;
  return copy_checked(msg.x_hat, msg.nx, n, out.x_hat);
}

bool from_wire(const ncs::actuation_t& msg, int m, ActuationSample& out, std::int64_t& sent) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  sent = msg.sent_ns;
  return copy_checked(msg.u, msg.nu, m, out.u);
}

bool from_wire(const ncs::truth_t& msg, int n, int m, int p, TruthSample& out) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, msg.flags);
  return copy_checked(msg.x, msg.nx, n, out.x) &&
         copy_checked(msg.u_applied, msg.nu, m, out.u_applied) &&
         copy_checked(msg.y, msg.ny, p, out.y);
}

ncs::filter_step_t to_wire(const FilterStep& step, std::int64_t sent) {
  ncs::filter_step_t m;
  m.k = static_cast<std::int64_t>(step.header.k);
  m.t_ns = step.header.t_ns;
  m.sent_ns = sent;
  m.measured = step.measured;
  m.nx = static_cast<std::int16_t>(step.x_prior.size());
  m.x_prior = to_std(step.x_prior);
  m.x_post = to_std(step.x_post);
  m.trace_P_prior = step.trace_P_prior;
  return m;
}

bool from_wire(const ncs::filter_step_t& msg, int n, FilterStep& out) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  out.header = header_of(msg.k, msg.t_ns, 0);
  out.measured = msg.measured != 0;
  out.trace_P_prior = msg.trace_P_prior;
  return copy_checked(msg.x_prior, msg.nx, n, out.x_prior) &&
         copy_checked(msg.x_post, msg.nx, n, out.x_post);
}

ncs::residual_t to_residual(const ResidualReport& report, std::int64_t sent) {
  ncs::residual_t m;
  m.k = static_cast<std::int64_t>(report.header.k);
  m.t_ns = report.header.t_ns;
  m.sent_ns = sent;
  m.z = report.z;
  m.nr = static_cast<std::int16_t>(report.r.size());
  m.r = to_std(report.r);
  m.ndet = static_cast<std::int16_t>(report.detectors.size());
  for (const auto& d : report.detectors) {
    m.detector.push_back(d.name);
    m.statistic.push_back(d.statistic);
    m.threshold.push_back(d.threshold);
    m.alarm.push_back(d.alarm);
  }
  return m;
}

bool from_wire(const ncs::residual_t& msg, int p, ResidualReport& out) {
  if (!header_ok(msg.k, msg.t_ns)) return false;
  const auto ndet = static_cast<std::size_t>(msg.ndet);
  if (msg.ndet < 0 || ndet > kMaxDetectors || msg.detector.size() != ndet ||
      msg.statistic.size() != ndet || msg.threshold.size() != ndet || msg.alarm.size() != ndet)
    return false;
  out.header = header_of(msg.k, msg.t_ns, 0);
  out.z = msg.z;
  if (msg.nr == 0 && msg.r.empty()) {
    out.r.resize(0);
  } else if (!copy_checked(msg.r, msg.nr, p, out.r)) {
    return false;
  }
  out.detectors.resize(ndet);
  for (std::size_t i = 0; i < ndet; ++i) {
    if (msg.detector[i].empty()) return false;
    out.detectors[i] = {msg.detector[i], msg.statistic[i], msg.threshold[i], msg.alarm[i] != 0};
  }
  return true;
}

}  // namespace ncs::transport
