#include "ncs/estimator/estimator.hpp"

namespace ncs {

Estimator::Estimator(const Scenario& s, const SystemDesign& d)
    : op_(d.op),
      use_applied_(s.estimator.input == EstimatorInput::kApplied),
      hold_across_losses_(s.plant.missing_command == MissingCommand::kHold),
      observer_(d.discrete, s.estimator.W, s.estimator.V,
                s.estimator.gain == KalmanGain::kSteady ? LinearObserver::Gain::kFixed
                                                        : LinearObserver::Gain::kTimeVarying,
                d.observer, s.estimator.x0 - d.op.x, d.P0),
      monitor_(s.monitor, d.discrete.p(), s.plant.Ts),
      watermark_(s.controller.watermark_seed, s.controller.watermark_sigma, d.discrete.m()),
      delay_periods_(static_cast<std::uint64_t>(d.delayed.whole_periods)),
      CG0_(d.discrete.C * d.delayed.Gamma0),
      CG1_(d.discrete.C * d.delayed.Gamma1) {
  observer_.set_input_timing(d.delayed.Gamma0, d.delayed.Gamma1);
  for (auto& c : commands_) c = op_.u;
  command_k_.fill(~0ull);
}

void Estimator::on_command(std::uint64_t k, const Vector& u) {
  if (u.size() != op_.u.size() || !u.allFinite()) return;
  commands_[k % kCommandHistory] = u;
  command_k_[k % kCommandHistory] = k;
}

const Vector& Estimator::command_for(std::uint64_t k) const {
  // Without its own command the plant applies u⁰ (missing_command = zero) ...
  if (!hold_across_losses_) {
    const std::size_t i = k % kCommandHistory;
    return command_k_[i] == k ? commands_[i] : op_.u;
  }
  // ... or keeps the previous one: search back.
  const Vector* best = nullptr;
  std::uint64_t best_k = 0;
  for (std::size_t i = 0; i < kCommandHistory; ++i) {
    const std::uint64_t j = command_k_[i];
    if (j != ~0ull && j <= k && (!best || j > best_k)) {
      best = &commands_[i];
      best_k = j;
    }
  }
  return best ? *best : op_.u;  // nothing known: assume the nominal input
}

const Vector& Estimator::input_at(std::uint64_t j, const Vector* report) const {
  if (use_applied_) {
    if (report) return *report;
    if (last_k_ && *last_k_ == j) return report_u_;  // the previous sample's report
  }
  // Sample i's command lands d periods and a fraction after t_i: by t_j, those up to
  // j − 1 − d have (a fraction of zero lands at t_{i+d} itself, after that sample).
  if (j < delay_periods_ + 1) return op_.u;
  return command_for(j - 1 - delay_periods_);
}

void Estimator::predict_into(std::uint64_t k, const Vector* report) {
  u_end_dev_ = input_at(k, report) - op_.u;
  // Γ₁ weighs what acted from t_{k−1} until the command landed: the previous input, or
  // u⁰ where the plant returns to it at every sample (missing_command = zero).
  if (hold_across_losses_)
    u_dev_ = input_at(k - 1, nullptr) - op_.u;
  else
    u_dev_.setZero(op_.u.size());
  observer_.predict(u_end_dev_, u_dev_);
}

void Estimator::record_step(std::uint64_t k, bool measured) {
  if (steps_used_ == steps_.size()) steps_.emplace_back();
  FilterStep& step = steps_[steps_used_++];
  step.header = SampleHeader{};
  step.header.k = k;
  step.measured = measured;
  step.x_prior = observer_.x_prior() + op_.x;
  step.x_post = observer_.x_post() + op_.x;
  step.trace_P_prior = observer_.P_prior().trace();
}

bool Estimator::on_tick(std::int64_t now_ns) { return monitor_.on_tick(now_ns); }

void Estimator::on_auth_failure() { monitor_.on_auth_failure(); }

void Estimator::on_deadline_missed() { monitor_.on_deadline_missed(); }

std::optional<EstimateUpdate> Estimator::on_measurement(const SampleHeader& h, const Vector& y,
                                                        const Vector& u_applied,
                                                        std::int64_t arrival_ns) {
  if (y.size() != op_.y.size() || u_applied.size() != op_.u.size() || !y.allFinite() ||
      !u_applied.allFinite()) {
    ++counters_.malformed;
    return std::nullopt;
  }
  if (last_k_ && h.k == *last_k_) {
    ++counters_.duplicate;
    monitor_.on_discarded();
    return std::nullopt;
  }
  if (last_k_ && h.k < *last_k_) {
    ++counters_.stale;
    monitor_.on_discarded();
    return std::nullopt;
  }
  EstimateUpdate out;
  steps_used_ = 0;
  // Bridge lost samples: predict with the commands sent for them, skip their update.
  for (std::uint64_t j = last_k_ ? *last_k_ + 1 : 0; j < h.k; ++j) {
    if (j > 0) predict_into(j, nullptr);
    observer_.skip();
    if (h.k - j < kMaxRecordedSteps) {
      record_step(j, false);
    } else {
      ++counters_.unrecorded_steps;
    }
    ++counters_.missing;
    ++out.missed_before;
  }
  // Inputs over [t_{k−1}, t_k): what the plant reports, or what the controller sent.
  if (h.k > 0) predict_into(h.k, &u_applied);
  report_u_ = u_applied;
  y_dev_ = y - op_.y;
  const Innovation& innov = observer_.correct(y_dev_);
  record_step(h.k, true);
  MonitorSample sample;
  sample.innovation = &innov;
  sample.k = h.k;
  sample.arrival_ns = arrival_ns;
  sample.missed_before = out.missed_before;
  if (watermark_.enabled() && h.k > delay_periods_) {
    // The prediction used inputs carrying e_{k−1−d} (through Γ₀) and e_{k−2−d} (Γ₁); a
    // measurement that no longer responds to them (replay) leaves −C (Γ₀ e_{k−1−d} +
    // Γ₁ e_{k−2−d}) in r_k. See WatermarkDetector.
    watermark_.excitation(h.k - 1 - delay_periods_, excitation_);
    watermark_response_.noalias() = CG0_ * excitation_;
    if (hold_across_losses_ && h.k >= delay_periods_ + 2) {  // zero: u⁰ before the landing
      watermark_.excitation(h.k - 2 - delay_periods_, excitation_before_);
      watermark_response_.noalias() += CG1_ * excitation_before_;
    }
    sample.watermark_response = &watermark_response_;
  }
  out.alarm = monitor_.update(sample);
  out.innovation = &innov;
  out.header = h;
  if (out.alarm) out.header.flags |= kFlagAlarm;
  x_hat_ = observer_.x_post() + op_.x;
  out.x_hat = &x_hat_;
  out.steps = steps_.data();
  out.step_count = steps_used_;
  last_k_ = h.k;
  ++counters_.accepted;
  return out;
}

}  // namespace ncs
