// Fuzz target scenario: TOML text through the scenario reader with all its validation
// (load_scenario_string: toml++'s parser, every table's keys, the registries of models,
// detectors and attacks, the model's construction and parameter ranges, the sample cap).
//
// Properties: the reader either returns a scenario or throws ScenarioError, whose message
// names the file first ("FILE:LINE: key: ..." or "FILE: ..."); any other exception
// or a crash is a finding. A scenario it returns has a model with sizes >= 1, a finite
// Ts > 0, a finite duration and a sample count within the cap it was read with, and an
// attack window inside the run, and the text the reader writes back for a run directory
// (apply_overrides) loads as a scenario of the same name, plant, run length and noise.
#include <cmath>
#include <string>

#include "fuzz_check.hpp"
#include "ncs/core/registry.hpp"
#include "ncs/core/scenario.hpp"

namespace {

// As if the text were a file among the shipped scenarios, so their relative key files
// resolve (and a CAN link with SecOC can load).
constexpr const char* kSource = NCS_SOURCE_DIR "/scenarios/fuzz.toml";
// The largest sample cap `max_samples` may set (docs/security.md: up to 1e9).
constexpr double kLargestSampleCap = 1e9;

void check_scenario(const ncs::Scenario& s) {
  NCS_FUZZ_CHECK(s.model != nullptr);
  NCS_FUZZ_CHECK(s.model->n() >= 1 && s.model->m() >= 1 && s.model->p() >= 1);
  NCS_FUZZ_CHECK(std::isfinite(s.plant.Ts) && s.plant.Ts > 0.0);
  NCS_FUZZ_CHECK(std::isfinite(s.duration_s) && s.duration_s >= 0.0);
  NCS_FUZZ_CHECK(s.duration_s / s.plant.Ts <= kLargestSampleCap);
  const std::uint64_t samples = s.samples();
  const auto [first, last] = s.attack_window();
  NCS_FUZZ_CHECK(first <= samples || first >= last);
  NCS_FUZZ_CHECK(last <= samples);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const ncs::Scenario s = ncs::load_scenario_string(text, kSource);
    check_scenario(s);
    const ncs::Scenario again =
        ncs::load_scenario_string(ncs::apply_overrides(text, kSource, {}), kSource);
    NCS_FUZZ_CHECK(again.name == s.name && again.plant.model == s.plant.model);
    NCS_FUZZ_CHECK(again.plant.Ts == s.plant.Ts && again.duration_s == s.duration_s);
    NCS_FUZZ_CHECK(again.plant.W == s.plant.W && again.plant.V == s.plant.V);
    ++ncs::fuzz::accepted_inputs;
  } catch (const ncs::ScenarioError& e) {
    const std::string what = e.what();
    NCS_FUZZ_CHECK(what.rfind(std::string(kSource) + ":", 0) == 0);
  }
  return 0;
}
