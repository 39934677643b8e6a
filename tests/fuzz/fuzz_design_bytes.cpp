// Fuzz target design_bytes: the bytes `ncs run` hands its processes (NCS_DESIGN_FD) through
// decode_design, for the built-in scenario's text and seed.
//
// Properties: the decoder either returns a design or throws DesignDecodeError, whose
// message names the source first; any other exception, a crash or one allocation above
// 64 MB (-malloc_limit_mb, for inputs of a few kB) is a finding. A design it returns fits
// the scenario's model, the estimator and the controller are built from it as a process
// builds them (under the sanitizers a read past a matrix is a finding), and encoding it
// again gives the input byte for byte (every byte is a field, and no field has two
// encodings).
#include <string>

#include "fuzz_check.hpp"
#include "ncs/controller/state_feedback.hpp"
#include "ncs/core/design_codec.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/estimator/estimator.hpp"

namespace {
constexpr const char* kSource = "fuzz design";
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const ncs::Scenario scenario = ncs::default_scenario();
  const std::string& text = ncs::default_scenario_text();
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const ncs::SystemDesign d = ncs::decode_design(bytes, text, scenario.seed, scenario, kSource);
    NCS_FUZZ_CHECK(d.K.rows() == scenario.model->m() && d.K.cols() == scenario.model->n());
    NCS_FUZZ_CHECK(d.observer.M.rows() == scenario.model->n());
    NCS_FUZZ_CHECK(ncs::encode_design(d, text, scenario.seed) == bytes);
    const ncs::Estimator estimator(scenario, d);
    const ncs::StateFeedbackController controller(scenario, d);
    ++ncs::fuzz::accepted_inputs;
  } catch (const ncs::DesignDecodeError& e) {
    const std::string what = e.what();
    NCS_FUZZ_CHECK(what.rfind(std::string(kSource) + ":", 0) == 0);
  }
  return 0;
}
