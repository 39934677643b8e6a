#include "ncs/estimator/estimator_node_core.hpp"

#include <cmath>

#include "ncs/core/sample_clock.hpp"

namespace ncs {

EstimatorNodeCore::EstimatorNodeCore(const Scenario& s, const SystemDesign& d, Outputs& outputs)
    : estimator_(s, d), outputs_(outputs), period_ns_(period_ns_of(s.plant.Ts)) {
  for (const auto& det : estimator_.monitor().detectors())
    report_.detectors.push_back({det->name(), 0.0, det->threshold(), false});
}

void EstimatorNodeCore::on_sensor(const SensorSample& sample, std::int64_t now_ns) {
  // Before anything else: a gap bridged to a forged index would be ~10^12 filter steps.
  if (from_the_future(sample.header.k, now_ns, period_ns_)) return void(++samples_future_);
  // The plant's report of commands that failed authentication feeds the "auth" detector.
  if (sample.header.flags & kFlagAuthFailure) estimator_.on_auth_failure();
  const auto est = estimator_.on_measurement(sample.header, sample.y, sample.u_applied, now_ns);
  if (!est) return;
  last_accepted_ = est->header.k;
  estimate_.header = est->header;
  estimate_.x_hat = *est->x_hat;  // into storage that is already sized: no allocation
  outputs_.send_estimate(estimate_, now_ns);
  report(est->header, est->innovation, now_ns);
  for (std::size_t i = 0; i < est->step_count; ++i) {
    step_ = est->steps[i];  // copies into storage that is already sized: no allocation
    step_.header.t_ns = static_cast<std::int64_t>(step_.header.k) * period_ns_;
    outputs_.publish_filter_step(step_, now_ns);
  }
}

void EstimatorNodeCore::on_command(const ActuationSample& command, std::int64_t now_ns) {
  if (from_the_future(command.header.k, now_ns, period_ns_)) return void(++commands_future_);
  estimator_.on_command(command.header.k, command.u);
}

void EstimatorNodeCore::on_tick(std::int64_t now_ns) {
  if (!estimator_.on_tick(now_ns)) return;
  // Tick at t_k + Ts/2: sample k − 1 had its whole period and half of the next. When it
  // never arrived (a DoS, a cut link), the alarm goes out for it without a residual.
  const auto k = static_cast<std::uint64_t>(now_ns / period_ns_);
  if (k == 0 || (last_accepted_ && *last_accepted_ >= k - 1)) return;
  SampleHeader h;
  h.k = k - 1;
  h.t_ns = static_cast<std::int64_t>(k - 1) * period_ns_;
  h.flags = kFlagAlarm;
  report(h, nullptr, now_ns);
}

void EstimatorNodeCore::report(const SampleHeader& h, const Innovation* innovation,
                               std::int64_t now_ns) {
  const auto& dets = estimator_.monitor().detectors();
  for (std::size_t i = 0; i < dets.size(); ++i) {
    report_.detectors[i].statistic = dets[i]->statistic();
    // Per sample: window_chi2's threshold depends on how full its window is.
    report_.detectors[i].threshold = dets[i]->threshold();
    report_.detectors[i].alarm = estimator_.monitor().alarms()[i];
  }
  report_.header = h;
  report_.z = innovation ? innovation->z : std::nan("");
  // Without an innovation r is empty; its buffer waits in spare_r_ rather than being freed
  // and allocated again at the next sample (at most one of the two holds it).
  if (innovation) {
    if (report_.r.size() == 0) report_.r.swap(spare_r_);
    report_.r = innovation->r;
  } else if (report_.r.size() > 0) {
    report_.r.swap(spare_r_);
  }
  outputs_.publish_residual(report_, now_ns);
}

CounterList EstimatorNodeCore::counters() const {
  const auto& e = estimator_.counters();
  CounterList out;
  add_counter(out, "accepted", e.accepted);
  add_counter(out, "missing", e.missing);
  add_counter(out, "stale", e.stale);
  add_counter(out, "duplicate", e.duplicate);
  add_counter(out, "malformed", e.malformed);
  add_counter(out, "unrecorded_steps", e.unrecorded_steps);
  add_counter(out, "samples_future", samples_future_);
  add_counter(out, "commands_future", commands_future_);
  return out;
}

}  // namespace ncs
