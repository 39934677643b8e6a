#include "ncs/launch/simulation.hpp"

#include <fmt/format.h>

#include <chrono>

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

SimulationResult simulate(const Scenario& s, const SystemDesign& d, const SimulationOptions& opt) {
  const auto wall_start = std::chrono::steady_clock::now();
  PlantSimulator plant(s.model, s.plant, opt.seed);
  Estimator estimator(s, d);
  StateFeedbackController controller(s, d);

  std::vector<std::string> names;
  for (const auto& det : estimator.monitor().detectors()) names.push_back(det->name());
  RunEvaluator eval(s, d, names);
  if (opt.timeseries_csv) *opt.timeseries_csv << timeseries_header(s, names) << '\n';

  std::string line;
  Vector x_true(s.model->n());
  const std::uint64_t N = s.samples();
  for (std::uint64_t k = 0; k < N; ++k) {
    const std::int64_t t_k = static_cast<std::int64_t>(k) * plant.period_ns();
    plant.advance_to(t_k);
    const Measurement& meas = plant.sample();  // x_k, including the process noise w_{k−1}
    x_true = plant.state();
    const auto est = estimator.on_measurement(meas.header, meas.y, meas.u_applied);
    if (est) {
      const Command& cmd = controller.on_estimate(est->header, est->x_hat);
      estimator.on_command(k, cmd.u);
      plant.apply(cmd.u);
      eval.on_estimate(k, x_true, est->x_hat);
      eval.on_alarms(k, estimator.monitor().alarms());
    }
    eval.on_truth(k, x_true, plant.applied_input());

    if (opt.timeseries_csv) {
      line.clear();
      fmt::format_to(std::back_inserter(line), "{:.9f},{}", static_cast<double>(t_k) * 1e-9, k);
      append(line, x_true);
      append(line, est ? est->x_hat : Vector::Constant(x_true.size(), std::nan("")));
      append(line, meas.y);
      append(line, plant.applied_input());
      const auto& dets = estimator.monitor().detectors();
      for (std::size_t i = 0; i < dets.size(); ++i) {
        fmt::format_to(std::back_inserter(line), ",{:.10g},{}", dets[i]->statistic(),
                       estimator.monitor().alarms()[i] ? 1 : 0);
      }
      line += '\n';
      *opt.timeseries_csv << line;
    }
  }
  SimulationResult r;
  r.score = eval.finish();
  r.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return r;
}

}  // namespace ncs
