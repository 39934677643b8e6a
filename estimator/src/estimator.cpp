#include "ncs/estimator/estimator.hpp"

namespace ncs {

Estimator::Estimator(const Scenario& s, const SystemDesign& d)
    : op_(d.op),
      use_applied_(s.estimator.input == "applied"),
      observer_(d.discrete, s.estimator.W, s.estimator.V,
                s.estimator.gain == "steady" ? LinearObserver::Gain::kFixed
                                             : LinearObserver::Gain::kTimeVarying,
                d.observer, s.estimator.x0 - d.op.x, d.P0),
      monitor_(d.discrete.p(), s.monitor.alpha, s.monitor.detectors, s.monitor.cusum_bias) {
  for (auto& c : commands_) c = op_.u;
  command_k_.fill(~0ull);
}

void Estimator::on_command(std::uint64_t k, const Vector& u) {
  if (u.size() != op_.u.size() || !u.allFinite()) return;
  commands_[k % kCommandHistory] = u;
  command_k_[k % kCommandHistory] = k;
}

const Vector& Estimator::command_for(std::uint64_t k) const {
  const auto i = k % kCommandHistory;
  return command_k_[i] == k ? commands_[i] : op_.u;  // unknown: assume the nominal input
}

std::optional<EstimateUpdate> Estimator::on_measurement(const SampleHeader& h, const Vector& y,
                                                        const Vector& u_applied) {
  if (y.size() != op_.y.size() || u_applied.size() != op_.u.size() || !y.allFinite() ||
      !u_applied.allFinite()) {
    ++counters_.malformed;
    return std::nullopt;
  }
  if (last_k_ && h.k == *last_k_) {
    ++counters_.duplicate;
    return std::nullopt;
  }
  if (last_k_ && h.k < *last_k_) {
    ++counters_.stale;
    return std::nullopt;
  }
  EstimateUpdate out;
  // Bridge lost samples: predict with the commands sent for them, skip their update.
  for (std::uint64_t j = last_k_ ? *last_k_ + 1 : 0; j < h.k; ++j) {
    if (j > 0) {
      u_dev_ = command_for(j - 1) - op_.u;
      observer_.predict(u_dev_);
    }
    observer_.skip();
    ++counters_.missing;
    ++out.missed_before;
  }
  if (h.k > 0) {
    // Input over [t_{k−1}, t_k): what the plant applied, or what the controller sent.
    u_dev_ = (use_applied_ ? u_applied : command_for(h.k - 1)) - op_.u;
    observer_.predict(u_dev_);
  }
  y_dev_ = y - op_.y;
  const Innovation& innov = observer_.correct(y_dev_);
  out.alarm = monitor_.update(innov);
  out.innovation = &innov;
  out.header = h;
  if (out.alarm) out.header.flags |= kFlagAlarm;
  x_hat_ = observer_.x_post() + op_.x;
  out.x_hat = &x_hat_;
  last_k_ = h.k;
  ++counters_.accepted;
  return out;
}

}  // namespace ncs
