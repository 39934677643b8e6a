// The DBC (Vector CANdb++ text) of a scenario's CAN links, signals named from the model.
#pragma once

#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"
#include "ncs/transport/sample_channel.hpp"

namespace ncs::can {

/// One block of ids to describe: a link's own, or its upstream block when a gateway sits on it.
struct DbcLink {
  std::string name;  ///< "SENSOR", "SENSOR_UPSTREAM", ...: message names NCS_<name>_<frame>
  transport::SampleKind kind = transport::SampleKind::kSensor;
  CanLinkConfig config;
  /// The model's names of the sample's elements, with units ("theta [rad]"): a (y, x̂ or u),
  /// then b (the sensor link's applied input u; empty on the other links).
  std::vector<std::string> elements_a, elements_b;
  std::string sender, receiver;  ///< DBC nodes: PLANT, ESTIMATOR, CONTROLLER, ATTACKER
};

/// The id blocks `scenario` puts on CAN: each link with transport = "can" at its ids, scale
/// and frame format, plus the upstream block (ids + 0x400) of a link an attacker intercepts.
/// A scenario with no CAN link gets all three links at the default ids, classic and FD
/// (what they would carry over CAN): msgs/ncs.dbc is that for the built-in cart-pole.
std::vector<DbcLink> dbc_links(const Scenario& scenario);

/// The DBC text: per frame a message with SEQ, AUTH, FLAGS (and RESERVED on FD) and one
/// signal per element, named from the model ("theta", unit "rad"; "F_applied" for the input
/// the plant reports on the sensor link, "theta_hat" on the estimate link); classic signals
/// int16 × scale with -32768 as NaN, FD signals float32. `title` goes into the file comment.
std::string write_dbc(const std::vector<DbcLink>& links, const std::string& title);

/// write_dbc(dbc_links(scenario)) with a comment naming the scenario and its model: what
/// `ncs dbc` writes, and (for the built-in cart-pole) msgs/ncs.dbc.
std::string scenario_dbc(const Scenario& scenario);

/// "theta [rad]" -> {"theta", "rad"}; a name without brackets has no unit.
std::pair<std::string, std::string> split_unit(const std::string& model_name);

}  // namespace ncs::can
