#include "ncs/launch/simulation.hpp"

#include <chrono>
#include <deque>
#include <functional>
#include <limits>
#include <optional>
#include <queue>
#include <utility>
#include <vector>

#include "ncs/attacker/attacker_node_core.hpp"
#include "ncs/controller/controller_node_core.hpp"
#include "ncs/estimator/estimator_node_core.hpp"
#include "ncs/launch/run_recorder.hpp"
#include "ncs/plant/plant_node_core.hpp"
#include "ncs/transport/links.hpp"
#include "ncs/transport/protocol.hpp"

namespace ncs {

namespace {

// Events at one instant keep the order they were scheduled in. An event is a handler and
// a slot in its owner's pool, so nothing allocates per sample once the pools are warm.
class EventQueue {
 public:
  using Handler = void (*)(void* owner, std::uint32_t slot);
  void at(std::int64_t t_ns, Handler handler, void* owner, std::uint32_t slot) {
    queue_.push({t_ns, seq_++, handler, owner, slot});
  }
  /// Runs every event due before t_ns, including those they schedule.
  void run_before(std::int64_t t_ns) {
    while (!queue_.empty() && queue_.top().t_ns < t_ns) {
      const Event e = queue_.top();
      queue_.pop();
      e.handler(e.owner, e.slot);
    }
  }

 private:
  struct Event {
    std::int64_t t_ns;
    std::uint64_t seq;
    Handler handler;
    void* owner;
    std::uint32_t slot;
    bool operator>(const Event& o) const { return t_ns != o.t_ns ? t_ns > o.t_ns : seq > o.seq; }
  };
  std::priority_queue<Event, std::vector<Event>, std::greater<>> queue_;
  std::uint64_t seq_ = 0;
};

// One channel of a link, as LCM has them: every subscriber hears every sample. A sample
// that fails authentication (a tampered one on a SecOC link, from a sender without the
// keys) reaches no subscriber; each receiving node counts it. Samples in flight wait in a
// pool of slots.
template <class Sample>
class VirtualChannel {
 public:
  using Handler = std::function<void(const Sample&, std::int64_t now_ns)>;
  explicit VirtualChannel(EventQueue& queue) : queue_(queue) {}
  void subscribe(Handler h) { handlers_.push_back(std::move(h)); }
  void on_rejected(std::function<void()> f) { rejected_handlers_.push_back(std::move(f)); }
  /// Delivers `s` to every subscriber at at_ns; `sent_ns` feeds `latency` when given.
  void deliver_at(const Sample& s, std::int64_t at_ns, bool authentic,
                  LatencyRecorder* latency = nullptr, std::int64_t sent_ns = 0) {
    std::uint32_t slot;
    if (free_.empty()) {
      slot = static_cast<std::uint32_t>(pool_.size());
      pool_.emplace_back();
    } else {
      slot = free_.back();
      free_.pop_back();
    }
    InFlight& f = pool_[slot];
    f.sample = s;  // reuses the slot's vectors: no allocation once warm
    f.at_ns = at_ns;
    f.sent_ns = sent_ns;
    f.latency = latency;
    f.authentic = authentic;
    queue_.at(at_ns, &VirtualChannel::fire, this, slot);
  }
  std::uint64_t rejected() const { return rejected_; }

 private:
  struct InFlight {
    Sample sample;
    std::int64_t at_ns = 0, sent_ns = 0;
    LatencyRecorder* latency = nullptr;
    bool authentic = true;
  };
  static void fire(void* self, std::uint32_t slot) {
    static_cast<VirtualChannel*>(self)->deliver(slot);
  }
  void deliver(std::uint32_t slot) {
    // Handlers may send on this channel again: the pool (a deque) keeps this slot in
    // place, and the slot is freed only once every handler has seen it.
    const InFlight& f = pool_[slot];
    if (f.latency) f.latency->add(f.at_ns - f.sent_ns);
    if (!f.authentic) {
      ++rejected_;
      for (const auto& r : rejected_handlers_) r();
    } else {
      for (const auto& h : handlers_) h(f.sample, f.at_ns);
    }
    free_.push_back(slot);
  }

  EventQueue& queue_;
  std::vector<Handler> handlers_;
  std::vector<std::function<void()>> rejected_handlers_;
  std::deque<InFlight> pool_;
  std::vector<std::uint32_t> free_;
  std::uint64_t rejected_ = 0;
};

// The sender's end of a link, impaired as ImpairedPublisher impairs it in a process.
template <class Sample>
class VirtualSender {
 public:
  /// `timed`: record each delivery's latency (a run without summaries never reads them).
  VirtualSender(VirtualChannel<Sample>& channel, const LinkConfig& link, std::uint64_t seed,
                std::size_t wire_bytes, bool timed)
      : channel_(channel),
        link_(link.impair, seed, link.name),
        bytes_(wire_bytes),
        timed_(timed) {}

  void send(const Sample& s, std::int64_t now_ns) {
    const auto d = link_.offer(now_ns, bytes_);
    for (int c = 0; c < d.copies; ++c)
      channel_.deliver_at(s, d.delivery_ns[static_cast<std::size_t>(c)], true,
                          timed_ ? &latency_ : nullptr, now_ns);
  }
  nlohmann::json json() const { return link_json(link_.counters(), latency_); }

 private:
  VirtualChannel<Sample>& channel_;
  ImpairedLink link_;
  std::size_t bytes_;
  LatencyRecorder latency_;
  bool timed_;
};

// What a rate-capped link carries per sample: its transport's wire size, as in ncs run.
std::size_t wire_bytes(const Scenario& s, const LinkConfig& link, transport::SampleKind kind) {
  return transport::link_wire_bytes(link, kind, {s.model->n(), s.model->m(), s.model->p()});
}

nlohmann::json counters_json(const CounterList& list) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, value] : list) j[name] = value;
  return j;
}

// The topology of `ncs run` in one process: the channels the processes would use (with a
// man in the middle, the sender's upstream channel apart from the link's own), each node
// core on its end, and the recorder where the launcher listens.
class VirtualLoop final : PlantNodeCore::Outputs,
                          EstimatorNodeCore::Outputs,
                          ControllerNodeCore::Outputs,
                          AttackerNodeCore::Outputs {
 public:
  VirtualLoop(const Scenario& s, const SystemDesign& d, const SimulationOptions& opt)
      : scenario_(s),
        summaries_(opt.summaries),
        recorder_(s, d, opt.timeseries_csv, RunRecorder::window_for(s)),
        plant_(s, opt.seed, *this),
        estimator_(s, d, *this),
        controller_(s, d, *this),
        sensor_tx_(mitm(s.links.sensor) ? sensor_upstream_ : sensor_, s.links.sensor, opt.seed,
                   wire_bytes(s, s.links.sensor, transport::SampleKind::kSensor),
                   opt.summaries),
        estimate_tx_(estimate_, s.links.estimate, opt.seed,
                     wire_bytes(s, s.links.estimate, transport::SampleKind::kEstimate),
                     opt.summaries),
        actuation_tx_(mitm(s.links.actuation) ? actuation_upstream_ : actuation_, s.links.actuation,
                      opt.seed,
                      wire_bytes(s, s.links.actuation, transport::SampleKind::kActuation),
                      opt.summaries) {
    if (s.attack) attacker_.emplace(s, d, static_cast<AttackerNodeCore::Outputs&>(*this));
    // Receivers, in the order the processes subscribe: the node, then the launcher.
    sensor_.subscribe(
        [this](const SensorSample& y, std::int64_t t) { estimator_.on_sensor(y, t); });
    sensor_.on_rejected([this] { estimator_.on_auth_failure(); });
    sensor_.subscribe([this](const SensorSample& y, std::int64_t) { recorder_.on_received(y); });
    estimate_.subscribe(
        [this](const EstimateSample& e, std::int64_t t) { controller_.on_estimate(e, t); });
    estimate_.subscribe(
        [this](const EstimateSample& e, std::int64_t) { recorder_.on_estimate(e); });
    actuation_.subscribe([this](const ActuationSample& u, std::int64_t t) {
      // End to end: from the instant of the sample it answers (on the plant's grid, as
      // ncs-plant stamps it; the message's t_ns is not trusted) to the plant applying it.
      // Latencies feed only the summary: a run without one records none.
      if (plant_.on_actuation(u, t) && summaries_)
        end_to_end_.add(t - static_cast<std::int64_t>(u.header.k) * plant_.simulator().period_ns());
    });
    actuation_.on_rejected([this] { plant_.on_auth_failure(); });
    // The commands as sent: on the upstream channel with a man in the middle.
    VirtualChannel<ActuationSample>& sent =
        mitm(s.links.actuation) ? actuation_upstream_ : actuation_;
    sent.subscribe([this](const ActuationSample& u, std::int64_t t) {
      estimator_.on_command(u, t);
      recorder_.on_command(u);
    });
    if (attacker_) {
      const auto& tapped = attacker_->attacker().tapped_links();
      if (tapped.sensor)
        (mitm(s.links.sensor) ? sensor_upstream_ : sensor_)
            .subscribe(
                [this](const SensorSample& y, std::int64_t t) { attacker_->on_sensor(y, t); });
      if (tapped.actuation)
        (mitm(s.links.actuation) ? actuation_upstream_ : actuation_)
            .subscribe([this](const ActuationSample& u, std::int64_t t) {
              attacker_->on_actuation(u, t);
            });
    }
  }

  SimulationResult run() {
    const std::int64_t period = plant_.simulator().period_ns();
    for (std::uint64_t k = 0; !plant_.done(); ++k) {
      const std::int64_t t_k = static_cast<std::int64_t>(k) * period;
      queue_.run_before(t_k);
      plant_.take_sample();
      // The estimator's clock ticks after each sample from tick 1 on, as its periodic
      // timer does in ncs run.
      if (k > 0) {
        const std::int64_t tick = estimator_.tick_ns(k);
        queue_.run_before(tick);
        estimator_.on_tick(tick);
      }
    }
    // The last sample drains through the loop, as ncs run waits for the command answering it.
    queue_.run_before(std::numeric_limits<std::int64_t>::max());
    SimulationResult r;
    r.score = recorder_.finish();
    if (!summaries_) return r;
    r.links = {{"sensor", sensor_tx_.json()},
               {"estimate", estimate_tx_.json()},
               {"actuation", actuation_tx_.json()}};
    r.end_to_end_latency_us = summary_us(end_to_end_);
    CounterList estimator = estimator_.counters(), plant = plant_.counters();
    add_counter(estimator, "auth_failures", sensor_.rejected());
    add_counter(plant, "auth_failures", actuation_.rejected());
    r.counters = {{"plant", counters_json(plant)},
                  {"estimator", counters_json(estimator)},
                  {"controller", counters_json(controller_.counters())}};
    if (attacker_) {
      r.counters["attacker"] = counters_json(attacker_->counters());
      r.counters["attacker"]["ground_truth_messages"] = attack_events_;
    }
    return r;
  }

 private:
  // A man in the middle: the sender publishes upstream, and only the attacker forwards.
  bool mitm(const LinkConfig& link) const { return transport::intercepted(scenario_, link); }
  void send_sensor(const SensorSample& y, std::int64_t now) override { sensor_tx_.send(y, now); }
  void publish_truth(const TruthSample& t, std::int64_t) override { recorder_.on_truth(t); }
  void send_estimate(const EstimateSample& e, std::int64_t now) override {
    estimate_tx_.send(e, now);
  }
  void publish_residual(const ResidualReport& r, std::int64_t now) override {
    // The residual channel is not impaired; the controller hears it as it is published.
    controller_.on_residual(r, now);
    recorder_.on_residual(r);
  }
  void publish_filter_step(const FilterStep& step, std::int64_t) override {
    recorder_.on_filter_step(step);  // evaluation only, like the truth
  }
  void send_command(const ActuationSample& u, std::int64_t now) override {
    actuation_tx_.send(u, now);
  }
  void forward_sensor(const SensorSample& y, std::int64_t at, bool tampered) override {
    const bool authentic =
        !tampered || attacker_->attacker().authenticates_on(scenario_.links.sensor);
    sensor_.deliver_at(y, at, authentic);
  }
  void forward_actuation(const ActuationSample& u, std::int64_t at, bool tampered) override {
    const bool authentic =
        !tampered || attacker_->attacker().authenticates_on(scenario_.links.actuation);
    actuation_.deliver_at(u, at, authentic);
  }
  void report_attack(const AttackEvent&, std::int64_t) override { ++attack_events_; }

  const Scenario& scenario_;
  bool summaries_;
  EventQueue queue_;
  VirtualChannel<SensorSample> sensor_{queue_}, sensor_upstream_{queue_};
  VirtualChannel<EstimateSample> estimate_{queue_};
  VirtualChannel<ActuationSample> actuation_{queue_}, actuation_upstream_{queue_};
  RunRecorder recorder_;
  PlantNodeCore plant_;
  EstimatorNodeCore estimator_;
  ControllerNodeCore controller_;
  std::optional<AttackerNodeCore> attacker_;
  VirtualSender<SensorSample> sensor_tx_;
  VirtualSender<EstimateSample> estimate_tx_;
  VirtualSender<ActuationSample> actuation_tx_;
  LatencyRecorder end_to_end_;
  std::uint64_t attack_events_ = 0;
};

}  // namespace

SimulationResult simulate(const Scenario& s, const SystemDesign& d, const SimulationOptions& opt) {
  // The run's seed drives all of its randomness, the watermark's too unless the scenario
  // fixes it: runs of a campaign that shared one excitation would not be independent.
  if (s.controller.watermark_sigma > 0.0 && !s.controller.watermark_seed_given &&
      s.controller.watermark_seed != derived_watermark_seed(opt.seed)) {
    Scenario reseeded = s;
    use_run_seed(reseeded, opt.seed);
    return simulate(reseeded, d, opt);  // once: the seeds now agree
  }
  const auto wall_start = std::chrono::steady_clock::now();
  VirtualLoop loop(s, d, opt);
  SimulationResult r = loop.run();
  r.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return r;
}

}  // namespace ncs
