// LCM wire types <-> the vectors and headers components see: the only code that knows both.
// from_wire() checks sizes and finiteness and returns false for a malformed message, which
// the caller counts; it never throws on bad input.
#pragma once

#include <ncs/actuation_t.hpp>
#include <ncs/estimate_t.hpp>
#include <ncs/filter_step_t.hpp>
#include <ncs/residual_t.hpp>
#include <ncs/sensor_t.hpp>
#include <ncs/truth_t.hpp>
#include <string>
#include <vector>

#include "ncs/core/samples.hpp"
#include "ncs/core/types.hpp"

namespace ncs::transport {

ncs::sensor_t to_wire(const SensorSample& sample, std::int64_t sent_ns);
ncs::estimate_t to_wire(const EstimateSample& sample, std::int64_t sent_ns);
ncs::actuation_t to_wire(const ActuationSample& sample, std::int64_t sent_ns);
ncs::truth_t to_wire(const TruthSample& truth, std::int64_t sent_ns);

/// Expected sizes: p outputs, m inputs, n states. `sent_ns` receives the sender's stamp.
bool from_wire(const ncs::sensor_t& msg, int p, int m, SensorSample& out, std::int64_t& sent_ns);
bool from_wire(const ncs::estimate_t& msg, int n, EstimateSample& out, std::int64_t& sent_ns);
bool from_wire(const ncs::actuation_t& msg, int m, ActuationSample& out, std::int64_t& sent_ns);
bool from_wire(const ncs::truth_t& msg, int n, int m, int p, TruthSample& out);

ncs::filter_step_t to_wire(const FilterStep& step, std::int64_t sent_ns);
/// A filter step of n states; tr P may be +inf or NaN (a diverged filter is news), the
/// estimates must be finite.
bool from_wire(const ncs::filter_step_t& msg, int n, FilterStep& out);

ncs::residual_t to_residual(const ResidualReport& report, std::int64_t sent_ns);
/// A residual report with p outputs (r empty or of size p) and at most kMaxDetectors
/// detectors whose arrays agree in length; statistics may be non-finite, names not empty.
bool from_wire(const ncs::residual_t& msg, int p, ResidualReport& out);
inline constexpr std::size_t kMaxDetectors = 64;

}  // namespace ncs::transport
