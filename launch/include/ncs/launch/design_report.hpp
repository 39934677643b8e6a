// `ncs design`: the design of a scenario as text for people and JSON for tools.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "ncs/core/system_design.hpp"

namespace ncs {

/// Detector thresholds for the scenario's monitor, by detector name.
nlohmann::json detector_thresholds(const Scenario& scenario);

/// The design as one line of JSON (`ncs design --json`).
std::string design_to_json(const Scenario& scenario, const SystemDesign& design);
std::string design_to_text(const Scenario& scenario, const SystemDesign& design);

}  // namespace ncs
