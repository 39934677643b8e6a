// stealthy: additive false-data injection y_a = y + a_k (Mo & Sinopoli 2010), planned once
// on the loop's deviation system against the known detector's budget (stealthy_plan.hpp).
// Unlike takeover it never looks at the measurement it alters: the estimator keeps its
// feedback, and the damage is what the budget buys.
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/non_central_chi_squared.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <tuple>

#include "ncs/attacker/attack.hpp"
#include "ncs/attacker/stealthy_plan.hpp"
#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/calibration.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

double chi2_deviation_budget(int dof, double alpha, double alarm_rate) {
  if (!(alarm_rate > alpha && alarm_rate < 1.0))
    throw std::invalid_argument(
        fmt::format("stealthy: alarm_rate {} must lie in (alpha = {}, 1)", alarm_rate, alpha));
  const double tau = chi_square_threshold(dof, alpha);
  using Ncx2 = boost::math::non_central_chi_squared_distribution<double>;
  return std::sqrt(Ncx2::find_non_centrality(dof, tau, 1.0 - alarm_rate));
}

double cusum_deviation_budget(int dof, double alpha, double bias, double alarm_rate) {
  if (!(alarm_rate > alpha && alarm_rate < 1.0))
    throw std::invalid_argument(
        fmt::format("stealthy: alarm_rate {} must lie in (alpha = {}, 1)", alarm_rate, alpha));
  // A pure function of its arguments costing some hundred Brook–Evans solves: once each.
  static std::mutex mu;
  static std::map<std::tuple<int, double, double, double>, double> cache;
  const std::lock_guard lock(mu);
  const auto key = std::make_tuple(dof, alpha, bias, alarm_rate);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  const double h = CusumDetector(dof, alpha, bias).threshold();
  const double target = 1.0 / alarm_rate;
  const auto arl = [&](double lambda) {
    const boost::math::non_central_chi_squared_distribution<double> nc(dof, lambda);
    const boost::math::chi_squared_distribution<double> central(dof);
    return cusum_average_run_length(
        [&](double x) {
          if (x <= 0.0) return 0.0;
          return lambda > 0.0 ? boost::math::cdf(nc, x) : boost::math::cdf(central, x);
        },
        bias, h);
  };
  double lo = 0.0, hi = 0.25;
  while (arl(hi) > target) {
    lo = hi;
    hi *= 2.0;
    if (hi > 1e4) throw std::runtime_error("stealthy: no CUSUM budget reaches that alarm rate");
  }
  for (int it = 0; it < 60 && hi - lo > 1e-7 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (arl(mid) > target ? lo : hi) = mid;
  }
  const double delta = std::sqrt(lo);  // the side whose alarm rate stays at or under the target
  cache.emplace(key, delta);
  return delta;
}

StealthyPlan plan_stealthy_attack(const Scenario& s, const SystemDesign& d) {
  const AttackConfig& a = s.attack.value();
  const StateSpace& D = d.discrete;
  const Eigen::Index n = D.n(), p = D.p();
  StealthyPlan plan;
  plan.detector = a.knows.detector;
  plan.alarm_rate = a.alarm_rate;
  plan.S = D.C * d.observer.P_prior * D.C.transpose() + s.estimator.V;
  const Eigen::LLT<Matrix> llt(plan.S);
  if (llt.info() != Eigen::Success)
    throw DesignError("stealthy: the residual covariance C P Cᵀ + V is not positive definite");
  const Matrix L = llt.matrixL();
  if (plan.detector == "cusum") {
    const double b =
        CusumDetector(static_cast<int>(p), s.monitor.alpha, s.monitor.cusum_bias).bias();
    plan.delta = cusum_deviation_budget(static_cast<int>(p), s.monitor.alpha, b, a.alarm_rate);
  } else {
    plan.delta = chi2_deviation_budget(static_cast<int>(p), s.monitor.alpha, a.alarm_rate);
  }
  plan.delta *= a.budget_factor;

  const auto [first, last] = s.attack_window();
  plan.first = first;
  const std::uint64_t end = std::max<std::uint64_t>(s.samples(), first + 1);
  plan.window = std::min(last, end) - first;
  const auto N = static_cast<std::size_t>(plan.window);
  const std::uint64_t T = end - first;  // deviations at k = first + t, t = 0..T−1

  const Matrix& A = D.A;
  const Matrix BK = D.B * d.K;
  const Matrix& M = d.observer.M;
  Matrix Phi = Matrix::Zero(2 * n, 2 * n), Gam(2 * n, p);
  Phi.topLeftCorner(n, n) = A - BK;
  Phi.topRightCorner(n, n) = BK;
  Phi.bottomRightCorner(n, n) = A;
  Gam << -BK * M, -A * M;
  Matrix Psi = Phi;
  Psi.rightCols(n) += Gam * D.C;  // after the window Δr = C Δe

  // G_l = Lᵀ Γᵀ (Φᵀ)^l: the column i of G_l H is Lᵀ g for state i, l samples before.
  std::vector<Matrix> G(N);
  Matrix PhiT_l = Matrix::Identity(2 * n, 2 * n);
  const Matrix LtGt = L.transpose() * Gam.transpose();
  double G_norm_sum = 0.0;
  for (std::size_t l = 0; l < N; ++l) {
    G[l] = LtGt * PhiT_l;
    G_norm_sum += G[l].norm();
    PhiT_l = Phi.transpose() * PhiT_l;
  }
  const double inf = std::numeric_limits<double>::infinity();
  const Matrix H = Matrix::Identity(2 * n, n);
  // Inside the window (t ≤ N) the bound grows with t: Σ_{l<t} ‖G_l h_i‖, largest at t = N.
  plan.bound = Vector::Zero(n);
  plan.bound_sample.assign(static_cast<std::size_t>(n), first);
  std::vector<std::uint64_t> best_t(static_cast<std::size_t>(n), 0);
  {
    Vector sum = Vector::Zero(n);
    for (std::size_t l = 0; l < N && l + 1 < T; ++l) {
      sum += (G[l] * H).colwise().norm().transpose();
      for (Eigen::Index i = 0; i < n; ++i) {
        if (plan.delta * sum(i) > plan.bound(i)) {
          plan.bound(i) = plan.delta * sum(i);
          best_t[static_cast<std::size_t>(i)] = l + 1;
        }
      }
    }
  }
  // After it the deviation runs free under Ψ: Σ_l ‖G_l (Ψᵀ)^s h_i‖ at t = N + s, until no
  // later sample can beat the best so far (δ Σ_l ‖G_l‖ ‖(Ψᵀ)^s h_i‖ is an upper bound).
  Matrix U = H;
  for (std::uint64_t t = N + 1; t < T && N > 0; ++t) {
    U = Psi.transpose() * U;
    if (!U.allFinite()) break;
    bool any = false;
    Vector sum = Vector::Zero(n);
    for (Eigen::Index i = 0; i < n; ++i)
      any = any || plan.delta * G_norm_sum * U.col(i).norm() > plan.bound(i);
    if (!any) break;
    for (std::size_t l = 0; l < N; ++l) sum += (G[l] * U).colwise().norm().transpose();
    for (Eigen::Index i = 0; i < n; ++i) {
      if (plan.delta * sum(i) > plan.bound(i)) {
        plan.bound(i) = plan.delta * sum(i);
        best_t[static_cast<std::size_t>(i)] = t;
      }
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(plan.bound(i))) plan.bound(i) = inf;
    plan.bound_sample[static_cast<std::size_t>(i)] = first + best_t[static_cast<std::size_t>(i)];
  }

  // The target: the state asked for, or the one the budget moves farthest in standard
  // deviations of the stationary closed loop (model units are not comparable across states).
  if (a.target_state >= 0) {
    plan.target = a.target_state;
  } else {
    Vector sd = Vector::Ones(n);
    if (const auto* basis = d.stability_basis())
      sd = basis->joint.diagonal().head(n).cwiseSqrt().cwiseMax(1e-300);
    Eigen::Index i = 0;
    plan.bound.cwiseQuotient(sd).maxCoeff(&i);
    plan.target = static_cast<int>(i);
  }

  // The sequence reaching the target's bound at t*: Δr_j = δ L (Lᵀ g_j) / ‖Lᵀ g_j‖ for
  // j < min(t*, N), zero after t* (it no longer moves Δx_i(t*)).
  const std::uint64_t t_star = best_t[static_cast<std::size_t>(plan.target)];
  Vector u = H.col(plan.target);
  for (std::uint64_t t = N + 1; t <= t_star; ++t) u = Psi.transpose() * u;
  const std::size_t active = static_cast<std::size_t>(std::min<std::uint64_t>(t_star, N));
  plan.residual_deviation.assign(N, Vector::Zero(p));
  for (std::size_t j = 0; j < active; ++j) {
    const Vector Ltg = G[active - 1 - j] * u;
    const double norm = Ltg.norm();
    if (norm > 1e-300 && std::isfinite(norm))
      plan.residual_deviation[j] = plan.delta * (L * Ltg) / norm;
  }
  plan.injection.assign(N, Vector::Zero(p));
  Vector z = Vector::Zero(2 * n);
  for (std::size_t j = 0; j < N; ++j) {
    plan.injection[j] = plan.residual_deviation[j] - D.C * z.tail(n);
    z = Phi * z + Gam * plan.residual_deviation[j];
  }
  return plan;
}

namespace {

class Stealthy final : public Attack {
 public:
  explicit Stealthy(const AttackContext& c) : plan_(plan_stealthy_attack(c.scenario, c.design)) {}
  AttackVerdict on_sensor(const AttackStep& step, Vector& y, Vector&) override {
    if (!step.on) return {};
    const std::uint64_t j = step.k - step.first;
    if (j < plan_.injection.size()) y += plan_.injection[static_cast<std::size_t>(j)];
    return {};
  }

 private:
  StealthyPlan plan_;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("stealthy", [] {
  AttackKind k;
  k.check = [](TableReader& r, const AttackConfig& a, const Scenario& s) {
    if (a.direction.size() > 0) {
      r.fail(r.find("direction"), "direction",
             "stealthy is now the additive injection y + a_k aimed at target_state (Mo & "
             "Sinopoli 2010) and takes no direction; the attack that replaces y and pushes x̂ "
             "along a direction is kind = \"takeover\"");
    }
    r.require(a.knows.model && a.knows.kalman_gain, "knows",
              "stealthy needs knows.model and knows.kalman_gain: it plans on the loop's model");
    r.require(!a.knows.detector.empty() && a.knows.threshold, "knows",
              "stealthy needs knows.detector and knows.threshold: its budget comes from them");
    r.require(a.alarm_rate > s.monitor.alpha && a.alarm_rate < 0.5, "alarm_rate",
              fmt::format("must lie in (alpha = {}, 0.5): the alarm probability the attacker "
                          "allows the detector it knows{}",
                          s.monitor.alpha,
                          r.find("alarm_rate")
                              ? ""
                              : fmt::format(" (not given: 1.2 alpha = {:g})", a.alarm_rate)));
  };
  k.scale = [](AttackConfig& a, double f) { a.budget_factor *= f; };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<Stealthy>(c);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
