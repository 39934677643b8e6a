#include "ncs/launch/simulation.hpp"

#include <fmt/format.h>

#include <chrono>
#include <deque>
#include <functional>
#include <queue>
#include <utility>

#include "ncs/attacker/attacker.hpp"
#include "ncs/controller/state_feedback.hpp"
#include "ncs/estimator/estimator.hpp"
#include "ncs/plant/plant_simulator.hpp"

namespace ncs {

std::string timeseries_header(const Scenario& s, const std::vector<std::string>& detectors) {
  const int n = s.model->n(), m = s.model->m(), p = s.model->p();
  std::string h = "t,k";
  for (int i = 0; i < n; ++i) h += fmt::format(",x{}", i + 1);
  for (int i = 0; i < n; ++i) h += fmt::format(",xhat{}", i + 1);
  for (int i = 0; i < p; ++i) h += fmt::format(",y{}", i + 1);
  for (int i = 0; i < m; ++i) h += fmt::format(",u{}", i + 1);
  for (const auto& d : detectors) h += fmt::format(",{0}_stat,{0}_alarm", d);
  return h;
}

namespace {

void append(std::string& line, const Vector& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    fmt::format_to(std::back_inserter(line), ",{:.10g}", v(i));
}

}  // namespace

nlohmann::json counters_json(const SimulationResult& r) {
  const auto& e = r.estimator;
  const auto& p = r.plant;
  return {{"estimator",
           {{"accepted", e.accepted},
            {"missing", e.missing},
            {"stale", e.stale},
            {"duplicate", e.duplicate},
            {"malformed", e.malformed}}},
          {"plant",
           {{"applied", p.applied},
            {"stale", p.stale},
            {"malformed", p.malformed},
            {"safe_input", p.safe_input}}},
          {"attacker",
           {{"dropped", r.attack.dropped},
            {"held", r.attack.held},
            {"spoofed", r.attack.spoofed},
            {"rejected_sensor", r.attack.rejected_sensor},
            {"rejected_actuation", r.attack.rejected_actuation}}}};
}

namespace {

// Payload bytes of each message's LCM encoding (fingerprint, header fields, arrays): what
// a rate-capped link has to carry.
std::size_t sensor_bytes(int p, int m) { return 8 + 24 + 4 + 2 + 8 * p + 2 + 8 * m; }
std::size_t vector_bytes(int n) { return 8 + 24 + 4 + 2 + 8 * n; }

// kSensorHeld / kActuationHeld: a sample the attacker delays, past the attacker already.
enum class Hop : std::uint8_t { kSensor, kEstimate, kActuation, kSensorHeld, kActuationHeld };

// A message in flight; payloads live in a pool so nothing allocates per sample.
struct Event {
  std::int64_t t_ns;
  std::uint64_t seq;  // ties at one instant keep send order
  Hop hop;
  std::uint32_t slot;
  bool operator>(const Event& o) const { return t_ns != o.t_ns ? t_ns > o.t_ns : seq > o.seq; }
};

struct Payload {
  SampleHeader header;
  Vector a, b;  // sensor: y, u_applied; estimate: x̂; actuation: u
  std::int64_t sent_ns = 0;
};

// What happened at sample k, kept until the sample is scored (one period later, when the
// input applied over [t_k, t_{k+1}) is known) — or longer, for late estimates.
struct SampleRecord {
  std::uint64_t k = ~0ull;
  Vector x, y, x_hat;
  bool estimated = false;
  std::vector<double> stat;
  std::vector<bool> alarm;
};

}  // namespace

SimulationResult simulate(const Scenario& s, const SystemDesign& d, const SimulationOptions& opt) {
  const auto wall_start = std::chrono::steady_clock::now();
  PlantSimulator plant(s.model, s.plant, opt.seed);
  Estimator estimator(s, d);
  StateFeedbackController controller(s, d);
  ImpairedLink sensor_link(s.links.sensor.impair, opt.seed, "sensor");
  ImpairedLink estimate_link(s.links.estimate.impair, opt.seed, "estimate");
  ImpairedLink actuation_link(s.links.actuation.impair, opt.seed, "actuation");
  LatencyRecorder sensor_latency, estimate_latency, actuation_latency, end_to_end;

  std::vector<std::string> names;
  for (const auto& det : estimator.monitor().detectors()) names.push_back(det->name());
  RunEvaluator eval(s, d, names);
  if (opt.timeseries_csv) *opt.timeseries_csv << timeseries_header(s, names) << '\n';

  const int n = s.model->n(), m = s.model->m(), p = s.model->p();
  // Estimates older than this many samples are no longer scored against the truth.
  constexpr std::size_t kHistory = 4096;
  std::vector<SampleRecord> history(kHistory);
  for (auto& r : history) {
    r.x.resize(n);
    r.y.resize(p);
    r.x_hat.resize(n);
    r.stat.assign(names.size(), 0.0);
    r.alarm.assign(names.size(), false);
  }
  auto record = [&](std::uint64_t k) -> SampleRecord* {
    SampleRecord& r = history[k % kHistory];
    return r.k == k ? &r : nullptr;
  };

  std::deque<Payload> pool;  // a deque: deliveries nest, and references must survive growth
  std::vector<std::uint32_t> free_slots;
  std::priority_queue<Event, std::vector<Event>, std::greater<>> queue;
  std::uint64_t seq = 0;
  std::function<void(const Event&)> deliver;
  auto send = [&](ImpairedLink& link, Hop hop, std::int64_t now, std::size_t bytes, auto&& fill) {
    const auto decision = link.offer(now, bytes);
    for (int c = 0; c < decision.copies; ++c) {
      std::uint32_t slot;
      if (free_slots.empty()) {
        slot = static_cast<std::uint32_t>(pool.size());
        pool.emplace_back();
      } else {
        slot = free_slots.back();
        free_slots.pop_back();
      }
      fill(pool[slot]);
      pool[slot].sent_ns = now;
      const Event ev{decision.delivery_ns[static_cast<std::size_t>(c)], seq++, hop, slot};
      // Arriving now with nothing else due first: the queue would hand it straight back.
      if (ev.t_ns == now && (queue.empty() || queue.top().t_ns > now)) {
        deliver(ev);
      } else {
        queue.push(ev);
      }
    }
  };

  // The estimator's side of the sensor link (after the attacker, if any).
  auto estimator_receives = [&](const Payload& msg, std::int64_t t) {
    if (msg.header.flags & kFlagAuthFailure) estimator.on_auth_failure();
    const auto est = estimator.on_measurement(msg.header, msg.a, msg.b, t);
    if (!est) return;
    const std::uint64_t k = est->header.k;
    const auto& dets = estimator.monitor().detectors();
    eval.on_alarms(k, estimator.monitor().alarms());
    // The alarm channel, as ncs-controller hears it: each residual sets or clears it.
    controller.on_alarm(est->alarm, est->header.t_ns);
    if (SampleRecord* r = record(k)) {
      r->x_hat = *est->x_hat;
      r->estimated = true;
      for (std::size_t i = 0; i < dets.size(); ++i) {
        r->stat[i] = dets[i]->statistic();
        r->alarm[i] = estimator.monitor().alarms()[i];
      }
      eval.on_estimate(k, r->x, *est->x_hat);
    }
    send(estimate_link, Hop::kEstimate, t, vector_bytes(n), [&](Payload& out) {
      out.header = est->header;
      out.a = *est->x_hat;
    });
  };
  std::uint32_t plant_flags = 0;  // raised on the plant's next sensor sample
  auto plant_receives = [&](const Payload& msg, std::int64_t t) {
    plant.advance_to(t);
    if (plant.apply_command(msg.header.k, msg.a)) end_to_end.add(t - msg.header.t_ns);
  };
  auto send_command = [&](const Command& cmd, std::int64_t t) {
    estimator.on_command(cmd.header.k, cmd.u);
    send(actuation_link, Hop::kActuation, t, vector_bytes(m), [&](Payload& out) {
      out.header = cmd.header;
      out.a = cmd.u;
    });
  };

  std::optional<Attacker> attacker;
  if (s.attack) attacker.emplace(s, d);
  AttackCounters attack_counters;
  auto hold = [&](Hop hop, std::int64_t at, const Payload& msg) {
    std::uint32_t slot;
    if (free_slots.empty()) {
      slot = static_cast<std::uint32_t>(pool.size());
      pool.emplace_back();
    } else {
      slot = free_slots.back();
      free_slots.pop_back();
    }
    pool[slot] = msg;
    queue.push(Event{at, seq++, hop, slot});
  };
  // The attacker's side of a link: returns after handing the sample (or not) onwards.
  // Deliveries nest (a sample can cause the next hop at once), so the altered copy is
  // local to each interception.
  auto intercept = [&](Payload& msg, std::int64_t t, bool sensor) {
    const LinkConfig& link = sensor ? s.links.sensor : s.links.actuation;
    auto receive = [&](const Payload& sample) {
      sensor ? estimator_receives(sample, t) : plant_receives(sample, t);
    };
    auto rejected = [&] {
      // The receiver's MAC check fails: counted there, and a network-level alarm source.
      if (sensor) {
        ++attack_counters.rejected_sensor;
        estimator.on_auth_failure();
      } else {
        ++attack_counters.rejected_actuation;
        plant_flags |= kFlagAuthFailure;
      }
    };
    Payload spoof = msg;
    const AttackVerdict v = sensor ? attacker->on_sensor(spoof.header, spoof.a, spoof.b)
                                   : attacker->on_actuation(spoof.header, spoof.a);
    const bool authentic = !v.tampered || attacker->authenticates_on(link);
    switch (v.action) {
      case AttackVerdict::Action::kDrop:
        ++attack_counters.dropped;
        return;
      case AttackVerdict::Action::kHold:
        ++attack_counters.held;
        hold(sensor ? Hop::kSensorHeld : Hop::kActuationHeld, t + v.hold_ns, msg);
        return;
      case AttackVerdict::Action::kForward:
        if (!authentic) return rejected();  // a gateway without keys: the sample is lost
        return receive(spoof);
      case AttackVerdict::Action::kSpoof:
        ++attack_counters.spoofed;
        if (sensor) {
          // The spoof races ahead of the genuine sample, which then arrives as a duplicate.
          if (authentic)
            receive(spoof);
          else
            rejected();
          return receive(msg);
        }
        // A command the plant takes as the newest one: the genuine k + 1 will be stale.
        receive(msg);
        spoof.header.k += 1;
        if (authentic)
          receive(spoof);
        else
          rejected();
        return;
    }
  };

  deliver = [&](const Event& ev) {
    Payload& msg = pool[ev.slot];
    const std::int64_t latency = ev.t_ns - msg.sent_ns;
    switch (ev.hop) {
      case Hop::kSensor:
        sensor_latency.add(latency);
        if (attacker && attacker->position().sensor) {
          intercept(msg, ev.t_ns, true);
        } else {
          estimator_receives(msg, ev.t_ns);
        }
        break;
      case Hop::kSensorHeld:
        estimator_receives(msg, ev.t_ns);
        break;
      case Hop::kEstimate:
        estimate_latency.add(latency);
        send_command(controller.on_estimate(msg.header, msg.a), ev.t_ns);
        break;
      case Hop::kActuation:
        actuation_latency.add(latency);
        if (attacker && attacker->position().actuation) {
          intercept(msg, ev.t_ns, false);
        } else {
          plant_receives(msg, ev.t_ns);
        }
        break;
      case Hop::kActuationHeld:
        plant_receives(msg, ev.t_ns);
        break;
    }
    free_slots.push_back(ev.slot);
  };

  std::string line;
  auto score = [&](std::uint64_t k, const Vector& u) {
    SampleRecord& r = *record(k);
    eval.on_truth(k, r.x, u);
    if (!opt.timeseries_csv) return;
    line.clear();
    fmt::format_to(std::back_inserter(line), "{:.9f},{}", static_cast<double>(k) * s.plant.Ts, k);
    append(line, r.x);
    append(line, r.estimated ? r.x_hat : Vector::Constant(n, std::nan("")));
    append(line, r.y);
    append(line, u);
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (r.estimated) {
        fmt::format_to(std::back_inserter(line), ",{:.10g},{}", r.stat[i], r.alarm[i] ? 1 : 0);
      } else {
        line += ",nan,0";
      }
    }
    line += '\n';
    *opt.timeseries_csv << line;
  };

  const std::uint64_t N = s.samples();
  // One sample more than scored: sample N closes the interval of sample N − 1.
  for (std::uint64_t k = 0; k <= N; ++k) {
    const std::int64_t t_k = static_cast<std::int64_t>(k) * plant.period_ns();
    while (!queue.empty() && queue.top().t_ns < t_k) {
      const Event ev = queue.top();
      queue.pop();
      deliver(ev);
    }
    plant.advance_to(t_k);
    const Measurement& meas = plant.sample();  // x_k, including the process noise w_{k−1}
    if (k > 0) score(k - 1, meas.u_applied);
    if (k == N) break;
    // Silence is news too: the network-level detectors look at the clock once a period.
    if (k > 0 && estimator.on_tick(t_k)) {
      SampleRecord* prev = record(k - 1);
      if (prev && !prev->estimated) eval.on_alarms(k - 1, estimator.monitor().alarms());
      controller.on_alarm(true, meas.header.t_ns);
      if (controller.reaction() != StateFeedbackController::AlarmReaction::kIgnore) {
        SampleHeader h = meas.header;
        send_command(controller.react(h), t_k);
      }
    }
    SampleRecord& r = history[k % kHistory];
    r.k = k;
    r.x = plant.state();
    r.y = meas.y;
    r.estimated = false;
    const std::uint32_t flags = std::exchange(plant_flags, 0u);  // raised since the last sample
    send(sensor_link, Hop::kSensor, t_k, sensor_bytes(p, m), [&](Payload& out) {
      out.header = meas.header;
      out.header.flags |= flags;
      out.a = meas.y;
      out.b = meas.u_applied;
    });
  }

  SimulationResult r;
  r.score = eval.finish();
  r.links = {{"sensor", link_json(sensor_link.counters(), sensor_latency)},
             {"estimate", link_json(estimate_link.counters(), estimate_latency)},
             {"actuation", link_json(actuation_link.counters(), actuation_latency)}};
  r.end_to_end_latency_us = end_to_end.summary_us();
  r.estimator = estimator.counters();
  r.plant = plant.counters();
  r.attack = attack_counters;
  r.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return r;
}

}  // namespace ncs
