#include "ncs/estimator/detectors.hpp"

namespace ncs {

namespace {

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "auth", {nullptr, [](const DetectorContext&) -> std::unique_ptr<Detector> {
               return std::make_unique<AuthFailureDetector>();
             }});

}  // namespace
}  // namespace ncs
