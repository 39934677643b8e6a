// The controller process's logic: certainty-equivalent state feedback on the estimate,
// u = u⁰ + Nu r − K (x̂ − x⁰ − Nx r), with set-point feedforward.
#pragma once

#include "ncs/core/system_design.hpp"

namespace ncs {

struct Command {
  SampleHeader header;  ///< header of the estimate (so of the sensor sample) it answers
  Vector u;             ///< commanded input, absolute units of the model
};

class StateFeedbackController {
 public:
  StateFeedbackController(const Scenario& scenario, const SystemDesign& design);

  /// The command for an estimate x̂_{k|k} (absolute). Saturation is the plant's job.
  const Command& on_estimate(const SampleHeader& h, const Vector& x_hat);

 private:
  Matrix K_;
  Vector x_target_, u_ff_;  ///< x⁰ + Nx r and u⁰ + Nu r, absolute
  Vector dx_;
  Command cmd_;
};

}  // namespace ncs
