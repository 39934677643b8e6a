// LCM wire types <-> the vectors and headers components see: the only code that knows both.
// from_wire() checks sizes and finiteness and returns false for a malformed message, which
// the caller counts; it never throws on bad input.
#pragma once

#include <ncs/actuation_t.hpp>
#include <ncs/estimate_t.hpp>
#include <ncs/residual_t.hpp>
#include <ncs/sensor_t.hpp>
#include <ncs/truth_t.hpp>
#include <string>
#include <vector>

#include "ncs/core/types.hpp"
#include "ncs/transport/wire_sample.hpp"

namespace ncs::transport {

ncs::sensor_t to_sensor(const SampleHeader& h, const Vector& y, const Vector& u_applied,
                        std::int64_t sent_ns);
ncs::estimate_t to_estimate(const SampleHeader& h, const Vector& x_hat, std::int64_t sent_ns);
ncs::actuation_t to_actuation(const SampleHeader& h, const Vector& u, std::int64_t sent_ns);
ncs::truth_t to_truth(const SampleHeader& h, const Vector& x, const Vector& u_applied,
                      std::int64_t sent_ns);

/// Expected sizes: p outputs, m inputs, n states.
bool from_wire(const ncs::sensor_t& msg, int p, int m, WireSample& out);
bool from_wire(const ncs::estimate_t& msg, int n, WireSample& out);
bool from_wire(const ncs::actuation_t& msg, int m, WireSample& out);
bool from_wire(const ncs::truth_t& msg, int n, int m, WireSample& out);

/// Per-detector monitor state for residual_t.
struct DetectorState {
  std::string name;
  double statistic = 0.0, threshold = 0.0;
  bool alarm = false;
};
ncs::residual_t to_residual(const SampleHeader& h, double z,
                            const std::vector<DetectorState>& detectors, std::int64_t sent_ns);

}  // namespace ncs::transport
