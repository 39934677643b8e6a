// replay: records record_s seconds of measurements before the attack, then plays them
// back in a loop (the watermark test exposes it).
#include <algorithm>
#include <cmath>
#include <vector>

#include "ncs/attacker/attack.hpp"
#include "ncs/core/table_reader.hpp"

namespace ncs {
namespace {

class Replay final : public Attack {
 public:
  explicit Replay(const AttackContext& c) {
    const auto len =
        static_cast<std::uint64_t>(std::llround(c.config.record_s / c.scenario.plant.Ts));
    record_first_ = c.first - std::min(c.first, len);
    recorded_.reserve(c.first - record_first_);
  }
  AttackVerdict on_sensor(const AttackStep& step, Vector& y, Vector&) override {
    if (step.k >= record_first_ && step.k < step.first) recorded_.push_back(y);
    if (step.on && !recorded_.empty()) y = recorded_[(step.k - step.first) % recorded_.size()];
    return {};
  }

 private:
  std::vector<Vector> recorded_;
  std::uint64_t record_first_ = 0;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("replay", [] {
  AttackKind k;
  k.check = [](TableReader& r, const AttackConfig& a, const Scenario&) {
    r.require(a.record_s > 0.0 && a.record_s <= a.start_s + 1e-12, "record_s",
              "replay records record_s seconds before start_s: 0 < record_s <= start_s");
  };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<Replay>(c);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
