#include "ncs/plant/plant_node_core.hpp"

#include <algorithm>
#include <utility>

#include "ncs/core/sample_clock.hpp"
#include "ncs/core/system_design.hpp"

namespace ncs {

PlantNodeCore::PlantNodeCore(const Scenario& s, std::uint64_t seed, Outputs& outputs)
    : sim_(s.model, s.plant, seed),
      outputs_(outputs),
      last_sample_(s.samples()),
      report_input_at_sample_(known_delay_splits_the_period(s)) {}

void PlantNodeCore::take_sample() {
  sim_.advance_to(next_sample_ns());
  const Measurement& meas = sim_.sample();  // x_k, including the process noise w_{k−1}
  // With a known delay inside a period the sensor reports the input in effect at t_k; the
  // estimator keeps the previous report, the input since t_{k−1}, so the two acting over a
  // period travel without a wider message. Otherwise (no delay, or whole periods) it reports
  // the period's time average: a command still lands after t_k by the loop's own latency
  // (a few per cent of Ts natively, most of it on an emulated CPU), and the average taken
  // as the period's input errs only to second order in that latency, where the value at
  // t_k errs to first. In virtual time both are the same. The truth keeps the average.
  SensorSample& sample = sensor_msg_;
  sample.header = meas.header;
  sample.y = meas.y;
  sample.u_applied = report_input_at_sample_ ? meas.u_end : meas.u_applied;
  if (std::exchange(auth_failure_pending_, false)) sample.header.flags |= kFlagAuthFailure;
  const std::int64_t now = meas.header.t_ns;
  outputs_.send_sensor(sample, now);
  truth_msg_.header = meas.header;
  truth_msg_.x = sim_.state();
  truth_msg_.u_applied = meas.u_applied;
  truth_msg_.y = meas.y;
  outputs_.publish_truth(truth_msg_, now);
  ++samples_;
}

bool PlantNodeCore::on_actuation(const ActuationSample& command, std::int64_t now_ns) {
  if (samples_ == 0) {
    ++early_commands_;  // before sample 0: no sample to answer
    return false;
  }
  // A command answers a sample this plant has taken: a later index is forged or corrupt,
  // and applied it would make every genuine command after it look stale.
  if (command.header.k >= samples_ + kSampleClockSlack) {
    ++future_commands_;
    return false;
  }
  const std::int64_t t = std::min(now_ns, next_sample_ns());
  if (t > sim_.time_ns()) sim_.advance_to(t);
  return sim_.apply_command(command.header.k, command.u);
}

CounterList PlantNodeCore::counters() const {
  const auto& pc = sim_.counters();
  CounterList out;
  add_counter(out, "samples", samples_);
  add_counter(out, "commands_applied", pc.applied);
  add_counter(out, "commands_stale", pc.stale + early_commands_);
  add_counter(out, "commands_malformed", pc.malformed);
  add_counter(out, "commands_future", future_commands_);
  add_counter(out, "safe_input", pc.safe_input);
  return out;
}

}  // namespace ncs
