#include "ncs/core/system_design.hpp"

#include <fmt/format.h>

#include <exception>
#include <future>
#include <tuple>
#include <utility>

#include "ncs/core/sample_clock.hpp"
#include "ncs/core/slicot.hpp"

namespace ncs {
namespace {

// Nx, Nu with x_ss = Nx r, u_ss = Nu r, C x_ss = r for the discrete model:
// [A − I, B; C, D] [Nx; Nu] = [0; I].
void reference_feedforward(const StateSpace& d, Matrix& Nx, Matrix& Nu) {
  const int n = d.n(), m = d.m(), p = d.p();
  Matrix Msys(n + p, n + m);
  Msys << d.A - Matrix::Identity(n, n), d.B, d.C, d.D;
  Matrix rhs = Matrix::Zero(n + p, p);
  rhs.bottomRows(p) = Matrix::Identity(p, p);
  const Matrix N = Msys.completeOrthogonalDecomposition().solve(rhs);
  if ((Msys * N - rhs).norm() > 1e-8 * (1.0 + Msys.norm())) {
    throw DesignError(
        "controller.reference: no equilibrium reaches that set-point (the steady-state "
        "equations [A − I, B; C, D][x; u] = [0; r] have no solution for every r)");
  }
  Nx = N.topRows(n);
  Nu = N.bottomRows(m);
}

ObserverDesign design_observer(const Scenario& s, const StateSpace& plant,
                               const StructuralReport& structure) {
  const auto& e = s.estimator;
  if (e.kind == EstimatorKind::kKalman) return design_kalman(plant, e.W, e.V, &structure);
  const auto poles = e.poles_domain == PoleDomain::kS ? poles_s_to_z(e.poles, s.plant.Ts) : e.poles;
  return design_luenberger(plant, poles, e.W, e.V, &structure);
}

// The controller's gain K and eigenvalues, and the set-point feedforward, into d.
void design_controller(const Scenario& s, SystemDesign& d) {
  const auto& c = s.controller;
  if (c.kind == ControllerKind::kLqr) {
    auto lqr = design_lqr(d.discrete, c.Q, c.R, &d.structure);
    d.K = std::move(lqr.K);
    d.eig_controller = std::move(lqr.eig);
  } else {
    const auto poles =
        c.poles_domain == PoleDomain::kS ? poles_s_to_z(c.poles, s.plant.Ts) : c.poles;
    if (!d.structure.stabilizable) {
      throw DesignError("controller: (A, B) is not stabilisable:\n" +
                        d.structure.describe_unstabilizable());
    }
    d.K = place(d.discrete.A, d.discrete.B, poles, true);
    d.eig_controller = eigenvalues(d.discrete.A - d.discrete.B * d.K);
  }
  if (c.reference.size() > 0) reference_feedforward(d.discrete, d.Nx, d.Nu);
}

}  // namespace

SystemDesign design_system(const Scenario& s) {
  SystemDesign d;
  d.op = s.model->operating_point();
  d.model = s.model->linearization();
  d.discrete = d.model.discrete() ? d.model : discretize_zoh(d.model, s.plant.Ts);
  // The observer, the zeros and the controller do not depend on each other: at n = 50 the
  // two Riccati equations and the zeros' QZ are most of the design, so the first two run on
  // threads of their own (SB02OD, AB08ND and DGGEV take no lock). A task is deferred when no
  // thread can be made. Errors are reported in the order the steps had when sequential.
  constexpr auto kPolicy = std::launch::async | std::launch::deferred;
  const StateSpace& model = d.model;
  const StateSpace& plant = d.discrete;
  const StructuralReport& structure = d.structure;
  // The zeros need no structure: they run beside its analysis, which would leave a core idle.
  auto zeros = std::async(kPolicy, [&model, &plant] {
    ComplexVector of_model = slicot::invariant_zeros(model.A, model.B, model.C, model.D);
    ComplexVector of_plant =
        model.discrete() ? of_model : slicot::invariant_zeros(plant.A, plant.B, plant.C, plant.D);
    return std::pair{std::move(of_model), std::move(of_plant)};
  });
  d.structure = analyze_structure(d.discrete.A, d.discrete.B, d.discrete.C, true);
  auto observer = std::async(
      kPolicy, [&s, &plant, &structure] { return design_observer(s, plant, structure); });
  // A discrete model is its own discretisation: one analysis serves both.
  d.structure_continuous =
      d.model.discrete() ? d.structure : analyze_structure(d.model.A, d.model.B, d.model.C, false);
  std::exception_ptr controller_error;
  try {
    design_controller(s, d);
  } catch (...) {
    controller_error = std::current_exception();
  }
  std::tie(d.invariant_zeros, d.invariant_zeros_discrete) = zeros.get();
  if (controller_error) std::rethrow_exception(controller_error);
  d.observer = observer.get();

  const auto& e = s.estimator;
  d.P0 = e.P0.size() > 0 ? e.P0 : d.observer.P_prior;
  d.delayed = discretize_zoh_delayed(d.model, s.plant.Ts, known_loop_delay_s(s));
  if (d.delayed.whole_periods > kMaxKnownDelayPeriods)
    throw DesignError(fmt::format(
        "estimator.delay_known: the links' delays add up to {} s, {} sample periods; the "
        "estimator follows a known delay of at most {} periods (set delay_known = false)",
        d.delayed.delay_s, d.delayed.whole_periods, kMaxKnownDelayPeriods));
  if (d.delayed.whole_periods > 0 || d.delayed.fraction_s > 0.0) {
    const StateSpace aug = d.delayed.augmented();
    Matrix K_ext = Matrix::Zero(d.K.rows(), aug.n());
    K_ext.leftCols(d.K.cols()) = d.K;
    d.eig_controller_delayed = eigenvalues(aug.A - aug.B * K_ext);
  }
  // The separation check (Eigen alone, a 2n-order eigenproblem) beside the stationary
  // covariances (SB03MD, SB04PD): at n = 50 each was a tenth of the design, one after the
  // other. Its errors come first, as when it ran first.
  auto separation = std::async(
      kPolicy, [&d] { return check_separation(d.discrete, d.K, d.observer, &d.eig_controller); });
  std::exception_ptr covariance_error;
  try {
    d.stationary_nominal = stationary_closed_loop_covariance(
        d.discrete, d.K, d.observer.M, s.plant.W, s.plant.V, {1.0, 1.0, s.plant.missing_command});
    // A command crosses the estimate link and the actuation link.
    const LoopArrivals arrivals{
        long_run_arrival(s.links.sensor.impair),
        long_run_arrival(s.links.estimate.impair) * long_run_arrival(s.links.actuation.impair),
        s.plant.missing_command};
    if (arrivals.sensor == 1.0 && arrivals.command == 1.0) {
      d.stationary_lossy = d.stationary_nominal;  // no loss: the same jump system
    } else {
      d.stationary_lossy = stationary_closed_loop_covariance(d.discrete, d.K, d.observer.M,
                                                             s.plant.W, s.plant.V, arrivals);
    }
  } catch (...) {
    covariance_error = std::current_exception();
  }
  d.separation = separation.get();
  if (covariance_error) std::rethrow_exception(covariance_error);
  return d;
}

const StationaryCovariance* SystemDesign::stability_basis() const {
  if (stationary_lossy.exists) return &stationary_lossy;
  if (stationary_nominal.exists) return &stationary_nominal;
  return nullptr;
}

double known_loop_delay_s(const Scenario& s) {
  if (!s.estimator.delay_known) return 0.0;
  const auto& l = s.links;
  return l.sensor.impair.delay_s + l.estimate.impair.delay_s + l.actuation.impair.delay_s;
}

bool known_delay_splits_the_period(const Scenario& s) {
  if (s.model->discrete()) return false;
  const std::int64_t period = period_ns_of(s.plant.Ts);
  return period > 0 && nanoseconds_of(known_loop_delay_s(s)) % period != 0;
}

double long_run_arrival(const ImpairmentConfig& impair) {
  if (!impair.burst) return 1.0 - impair.loss;
  const auto& b = *impair.burst;
  const double moves = b.p_good_bad + b.p_bad_good;
  const double pi_bad = moves > 0.0 ? b.p_good_bad / moves : 0.0;  // never moves: stays good
  return 1.0 - ((1.0 - pi_bad) * b.loss_good + pi_bad * b.loss_bad);
}

ComplexVector unstable_closed_loop_eigenvalues(const SystemDesign& d) {
  ComplexVector out;
  for (const auto z : d.separation.eig_joint)
    if (std::abs(z) >= 1.0 - 1e-9) out.push_back(z);
  for (const auto z : d.eig_controller_delayed)
    if (std::abs(z) >= 1.0 - 1e-9) out.push_back(z);
  return out;
}

}  // namespace ncs
