// What the attacker node does with each sample it intercepts, whatever carries it: the
// Attacker's verdict turned into forwarding, dropping, holding or spoofing, and the ground
// truth of each. `ncs sim` and ncs-attacker both run this. Times are plant time [ns].
#pragma once

#include <optional>

#include "ncs/attacker/attacker.hpp"
#include "ncs/core/counters.hpp"
#include "ncs/core/samples.hpp"

namespace ncs {

class AttackerNodeCore {
 public:
  class Outputs {
   public:
    virtual ~Outputs() = default;
    /// Puts a sample on the link towards its receiver at at_ns (≥ now). `tampered`: its
    /// values differ from the genuine ones (a receiver that authenticates may refuse it).
    virtual void forward_sensor(const SensorSample& sample, std::int64_t at_ns, bool tampered) = 0;
    virtual void forward_actuation(const ActuationSample& sample, std::int64_t at_ns,
                                   bool tampered) = 0;
    /// Ground truth for scoring only.
    virtual void report_attack(const AttackEvent& event, std::int64_t now_ns) = 0;
  };

  AttackerNodeCore(const Scenario& scenario, const SystemDesign& design, Outputs& outputs);

  /// A sensor sample heard on the link the attacker taps (man in the middle: the sender's
  /// upstream channel; injection: the link itself, where its own spoofs echo back).
  void on_sensor(const SensorSample& sample, std::int64_t now_ns);
  void on_actuation(const ActuationSample& sample, std::int64_t now_ns);

  const Attacker& attacker() const { return attacker_; }
  /// Per tapped link: sensor.forwarded, .dropped, .held, .spoofed, .echoes (and actuation.*).
  CounterList counters() const;

 private:
  struct Tap {
    bool used = false;
    std::optional<std::uint64_t> last_k;  // newest sample seen: spoofs echo back to us
    std::uint64_t forwarded = 0, dropped = 0, held = 0, spoofed = 0, echoes = 0;
  };
  /// False for an echo of a sample already answered.
  bool news(Tap& tap, std::uint64_t k);
  void report(bool sensor, std::uint64_t k, const AttackVerdict& v, std::int64_t now_ns);
  void count(Tap& tap, const AttackVerdict& v);

  Attacker attacker_;
  Outputs& outputs_;
  bool spoofs_;
  Tap sensor_, actuation_;
  // What goes on, reused per sample so the loop allocates nothing once they are sized.
  SensorSample sensor_out_;
  ActuationSample actuation_out_;
  AttackEvent event_;
};

}  // namespace ncs
