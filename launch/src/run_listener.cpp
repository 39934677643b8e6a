#include "run_listener.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>

#include <ncs/attack_t.hpp>
#include <ncs/estimate_t.hpp>
#include <ncs/filter_step_t.hpp>
#include <ncs/residual_t.hpp>
#include <ncs/sensor_t.hpp>
#include <ncs/truth_t.hpp>
#include <stdexcept>

#include "ncs/transport/links.hpp"
#include "ncs/transport/protocol.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

using transport::monotonic_ns;

RunListener::RunListener(const Scenario& s, const SystemDesign& d, transport::EventLoop& loop,
                         transport::LcmBus& bus, const std::string& event_log, std::ostream* csv,
                         std::vector<std::string> processes, Hooks hooks, double speed)
    : scenario_(s), hooks_(std::move(hooks)), recorder_(s, d, csv, RunRecorder::window_for(s)) {
  recorder_.estimates_heard_over_real_transports();
  if (!event_log.empty()) {
    log_ = std::make_unique<EventLogWriter>(event_log);
    loop.add_periodic(monotonic_ns() + kLogFlushPeriodNs, kLogFlushPeriodNs, [this](std::uint64_t) {
      if (!log_) return;
      try {
        log_->flush();
      } catch (const RunDirectoryError& e) {
        log_failure(e);
      }
    });
    bus.subscribe_every_channel(&RunListener::record_thunk, this);
  }
  // CAN and DDS links are heard through mirrors onto the launcher's LCM bus, so the one
  // scoring path below serves every transport.
  mirrors_ = transport::mirror_links_to_lcm({s, loop, bus, speed});
  const int n = s.model->n(), m = s.model->m(), p = s.model->p();
  // What the verdict reads beside the loop's own links: signed, by the one process that
  // may send it (control_auth.hpp); anything else is counted by the bus's authenticator.
  bus.subscribe_authenticated<ncs::attack_t>(transport::kAttackChannel, {transport::kAttacker},
                                             [this](const ncs::attack_t&, const std::string&) {
                                               ++attack_messages_;
                                               return true;
                                             });
  bus.subscribe_authenticated<heartbeat_t>(
      transport::kHeartbeatChannel, std::move(processes),
      [this](const heartbeat_t& hb, const std::string& sender) {
        if (hb.process != sender) return false;  // signed by one, speaking for another
        hooks_.heartbeat(hb);
        return true;
      });
  bus.subscribe_authenticated<truth_t>(transport::kTruthChannel, {transport::kPlant},
                                       [this, n, m, p](const truth_t& msg, const std::string&) {
                                         TruthSample t;
                                         if (!transport::from_wire(msg, n, m, p, t)) {
                                           ++malformed_;
                                           return false;
                                         }
                                         ++truths_;
                                         recorder_.on_truth(t);
                                         return true;
                                       });
  bus.subscribe_authenticated<filter_step_t>(
      transport::kFilterStepChannel, {transport::kEstimator},
      [this, n](const filter_step_t& msg, const std::string&) {
        FilterStep step;
        if (!transport::from_wire(msg, n, step)) {
          ++malformed_;
          return false;
        }
        recorder_.on_filter_step(step);
        return true;
      });
  bus.subscribe_authenticated<residual_t>(transport::kResidualChannel, {transport::kEstimator},
                                          [this, p](const residual_t& msg, const std::string&) {
                                            ResidualReport r;
                                            if (!transport::from_wire(msg, p, r)) {
                                              ++malformed_;
                                              return false;
                                            }
                                            if (r.any_alarm()) ++alarms_;
                                            recorder_.on_residual(r);
                                            return true;
                                          });
  // The measurement as the estimator's side of the link carries it (after any attacker).
  bus.subscribe<sensor_t>(s.links.sensor.channel,
                          [this, p, m](const sensor_t& msg, const lcm::ReceiveBuffer&) {
                            ++heard_[0];
                            if (msg.sent_ns > 0) sensor_latency_.add(monotonic_ns() - msg.sent_ns);
                            SensorSample sample;
                            std::int64_t sent_ns = 0;
                            if (!transport::from_wire(msg, p, m, sample, sent_ns))
                              return void(++malformed_);
                            recorder_.on_received(sample);
                          });
  bus.subscribe<estimate_t>(s.links.estimate.channel,
                            [this, n](const estimate_t& msg, const lcm::ReceiveBuffer&) {
                              ++heard_[1];
                              if (msg.sent_ns > 0)
                                estimate_latency_.add(monotonic_ns() - msg.sent_ns);
                              EstimateSample estimate;
                              std::int64_t sent_ns = 0;
                              if (!transport::from_wire(msg, n, estimate, sent_ns))
                                return void(++malformed_);
                              recorder_.on_estimate(estimate);
                            });
  // The commands as sent, and as they reach the plant: one channel unless intercepted.
  const std::string sent = transport::sender_channel(s, s.links.actuation);
  const bool intercepted = sent != s.links.actuation.channel;
  if (intercepted) {
    bus.subscribe<actuation_t>(
        sent, [this](const actuation_t& msg, const lcm::ReceiveBuffer&) { on_command_sent(msg); });
  }
  bus.subscribe<actuation_t>(
      s.links.actuation.channel,
      [this, intercepted](const actuation_t& msg, const lcm::ReceiveBuffer&) {
        const std::int64_t now = monotonic_ns();
        ++heard_[2];
        if (msg.sent_ns > 0) actuation_latency_.add(now - msg.sent_ns);
        if (!intercepted) on_command_sent(msg);
        // The plant applies only a command newer than the last one (no duplicates, no stale).
        if (clock_ && msg.k >= 0 &&
            (!last_actuation_k_ || static_cast<std::uint64_t>(msg.k) > *last_actuation_k_)) {
          last_actuation_k_ = static_cast<std::uint64_t>(msg.k);
          end_to_end_.add(now - clock_->monotonic_at(msg.t_ns));  // wall time
          if (hooks_.command_heard) hooks_.command_heard(*last_actuation_k_);
        }
      });
}

void RunListener::on_command_sent(const actuation_t& msg) {
  ActuationSample command;
  std::int64_t sent_ns = 0;
  if (!transport::from_wire(msg, scenario_.model->m(), command, sent_ns)) return void(++malformed_);
  recorder_.on_command(command);
}

void RunListener::record(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  if (!log_) return;
  try {
    log_->write(rbuf->recv_utime, channel, rbuf->data, rbuf->data_size);
    ++events_logged_;
  } catch (const RunDirectoryError& e) {
    log_failure(e);
  }
}

void RunListener::log_failure(const std::exception& e) {
  log_.reset();  // its destructor closes the file without another try at the buffer's bytes
  if (hooks_.log_failed) hooks_.log_failed(e.what());
}

bool RunListener::close_log() {
  if (!log_) return true;
  try {
    log_->close();
    log_.reset();
    return true;
  } catch (const RunDirectoryError& e) {
    log_failure(e);
    return false;
  }
}

RunEvaluator::Result RunListener::score(std::ostream& err) {
  RunEvaluator::Result r = recorder_.finish();
  const std::uint64_t N = scenario_.samples();
  if (recorder_.unscored() > 0)
    fmt::print(err, "ncs run: {} of {} samples not scored (truth message missing)\n",
               recorder_.unscored(), N);
  const auto& refused = recorder_.refused();
  if (refused.outside_run + malformed_ > 0)
    fmt::print(err, "ncs run: ignored {} messages with k outside 0..{} and {} malformed ones\n",
               refused.outside_run, N, malformed_);
  if (refused.late + refused.ahead_of_truth > 0)
    fmt::print(err,
               "ncs run: ignored {} messages for samples already scored ({} of them signed) and "
               "{} further ahead of the plant's truth than the recorder keeps\n",
               refused.late, refused.late_signed, refused.ahead_of_truth);
  return r;
}

nlohmann::json RunListener::links(
    const std::function<LinkCounters(const char*, const std::string&)>& link_counters) const {
  auto link = [&](const char* process, const char* name, const LatencyRecorder& latency,
                  std::uint64_t heard) {
    auto j = link_json(link_counters(process, fmt::format("link.{}.", name)), latency);
    j["received_by_launcher"] = heard;  // what the launcher itself heard
    return j;
  };
  return {{"sensor", link(transport::kPlant, "sensor", sensor_latency_, heard_[0])},
          {"estimate", link(transport::kEstimator, "estimate", estimate_latency_, heard_[1])},
          {"actuation", link(transport::kController, "actuation", actuation_latency_, heard_[2])}};
}

}  // namespace ncs
