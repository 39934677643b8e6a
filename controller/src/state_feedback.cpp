#include "ncs/controller/state_feedback.hpp"

#include <stdexcept>

namespace ncs {

StateFeedbackController::StateFeedbackController(const Scenario& s, const SystemDesign& d)
    : K_(d.K), x_target_(d.op.x), u_ff_(d.op.u) {
  if (s.controller.reference.size() > 0) {
    x_target_ += d.Nx * s.controller.reference;
    u_ff_ += d.Nu * s.controller.reference;
  }
  dx_.resize(K_.cols());
  cmd_.u = u_ff_;
}

const Command& StateFeedbackController::on_estimate(const SampleHeader& h, const Vector& x_hat) {
  if (x_hat.size() != K_.cols())
    throw std::invalid_argument("controller: estimate has the wrong size");
  dx_ = x_hat - x_target_;
  cmd_.u.noalias() = u_ff_ - K_ * dx_;
  cmd_.header = h;
  return cmd_;
}

}  // namespace ncs
