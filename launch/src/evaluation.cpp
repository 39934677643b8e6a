#include "ncs/launch/evaluation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>

#include "ncs/attacker/stealthy_plan.hpp"

namespace ncs {

namespace {

// `divergence_sigmas` = k names a k-σ event's probability p = P(|N(0,1)| > k); in dim z
// dimensions the same per-sample chance is the radius r with P(χ²(dim z) > r²) = p. In one
// dimension r = k. A fixed k = 10 in the Σ⁻¹ norm of a 64-state loop (dim z = 129) is
// crossed by chance in 3 % of samples: stable loops were called divergent.
double chi_square_radius(double sigmas, Eigen::Index dim) {
  const double p = std::erfc(sigmas / std::sqrt(2.0));
  if (!(p > 0.0)) return sigmas * std::sqrt(static_cast<double>(dim));  // k ≳ 38: no double p
  const boost::math::chi_squared law(static_cast<double>(dim));
  return std::max(sigmas, std::sqrt(boost::math::quantile(boost::math::complement(law, p))));
}
// Without a stationary covariance (no noise, or a loop that is not stable even with every
// sample), and inside an attack window, a loop is called divergent when a state deviation
// grows past this multiple of where it started (or of 1 when it starts at the set-point).
constexpr double kDivergenceFactor = 1e3;
// The filter's covariance has run away once tr P_{k|k−1} exceeds its steady value this
// many times over: a growth no run of the lost samples a stable filter recovers from
// shows at rates above Sinopoli's critical one (docs/design.md, "Stability verdict").
constexpr double kCovarianceGrowthLimit = 1e6;

// The inverse of a covariance block, positive definite: eigenvalues below 1e-12 of the
// largest are raised to it (a state no noise reaches would otherwise have σ = 0).
Matrix floored_inverse(const Matrix& S) {
  const Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * (S + S.transpose()));
  const double top = es.eigenvalues().maxCoeff();
  const Vector ev = es.eigenvalues().cwiseMax(1e-12 * top);
  return es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
}

double fraction(double num, double den) { return den > 0.0 ? num / den : std::nan(""); }
}  // namespace

nlohmann::json latency_json_us(const LatencyRecorder::Summary& s) {
  nlohmann::json edge_us = nlohmann::json::array();
  for (int i = 0; i <= LatencyRecorder::kBins; ++i) edge_us.push_back(LatencyRecorder::edge_us(i));
  const nlohmann::json histogram = {{"edges_us", edge_us}, {"counts", s.bins}};
  auto us = [](const std::optional<std::int64_t>& ns) {
    return ns ? nlohmann::json(static_cast<double>(*ns) * 1e-3) : nlohmann::json();
  };
  return {{"p50", us(s.p50_ns)},
          {"p99", us(s.p99_ns)},
          {"max", us(s.max_ns)},
          {"exact", s.exact},
          {"histogram", histogram}};
}

nlohmann::json link_json(const LinkCounters& c, const LatencyRecorder& latency) {
  return {{"sent", c.sent},
          {"delivered", c.delivered},
          {"dropped", c.dropped},
          {"duplicated", c.duplicated},
          {"reordered", c.reordered},
          {"late", c.late},
          {"latency_us", summary_us(latency)}};
}

std::pair<std::uint64_t, std::uint64_t> binomial_interval(std::uint64_t n, double p,
                                                          double confidence) {
  // Quantiles of a discrete distribution: round outward so the interval keeps its coverage.
  using namespace boost::math::policies;
  using outward = policy<discrete_quantile<integer_round_outwards>>;
  const boost::math::binomial_distribution<double, outward> bin(static_cast<double>(n), p);
  const double tail = 0.5 * (1.0 - confidence);
  const auto lo = static_cast<std::uint64_t>(boost::math::quantile(bin, tail));
  const auto hi =
      static_cast<std::uint64_t>(boost::math::quantile(boost::math::complement(bin, tail)));
  return {lo, hi};
}

RunEvaluator::RunEvaluator(const Scenario& s, const SystemDesign& d,
                           std::vector<std::string> detector_names)
    : scenario_(s),
      probe_(s, d),
      x_target_(d.op.x),
      u_target_(d.op.u),
      Q_(s.controller.Q),
      R_(s.controller.R),
      names_(std::move(detector_names)) {
  if (s.controller.reference.size() > 0) {
    x_target_ += d.Nx * s.controller.reference;
    u_target_ += d.Nu * s.controller.reference;
  }
  const int n = d.discrete.n();
  sq_err_sum_ = Vector::Zero(n);
  max_abs_ = Vector::Zero(n);
  divergence_bound_ = kDivergenceFactor * (1.0 + (s.plant.x0 - x_target_).cwiseAbs().maxCoeff());
  // The covariance rule. For the linear loop z⁺ = F z + G ν with Σ = E[F Σ Fᵀ] + E[G N Gᵀ],
  // the noise-free part of z never grows in the Σ⁻¹ norm (F Σ Fᵀ ≤ Σ), a marginal's
  // distance is at most the joint's, and the noise part is at most χ²(n) in it. So the
  // state stays within d₀ + k of the set-point but for a k-σ event, d₀ the initial
  // distance; 2·d₀ + k leaves d₀ for the linearisation error of a nonlinear plant.
  if (const auto* basis = d.stability_basis(); basis && basis->joint.trace() > 0.0) {
    const Matrix joint_inv = floored_inverse(basis->joint);
    Vector z0(basis->joint.rows());
    z0 << s.plant.x0 - x_target_, s.plant.x0 - s.estimator.x0, d.op.u - u_target_;
    d0_ = std::sqrt(std::max(0.0, z0.dot(joint_inv * z0)));
    Sxx_inv_ = floored_inverse(basis->joint.topLeftCorner(n, n));
    See_inv_ = floored_inverse(basis->joint.block(n, n, n, n));
    // With loss the stationary law is a switching system's, not Gaussian: its tails are
    // heavy near the critical rate, and only E[d²] = dim z is known. Markov's inequality
    // and a union bound over the run's N samples keep chance below 1 % per run with
    // k = √(100 · dim z · N), whatever the law; a divergent loop still crosses it (it
    // grows geometrically).
    sigma_multiple_ = chi_square_radius(s.expect.divergence_sigmas, basis->joint.rows());
    if (basis->arrival < 1.0 || basis->command_arrival < 1.0)
      sigma_multiple_ = std::max(
          sigma_multiple_, std::sqrt(100.0 * static_cast<double>(basis->joint.rows()) *
                                     static_cast<double>(std::max<std::uint64_t>(1, s.samples()))));
    sigma_bound_ = 2.0 * d0_ + sigma_multiple_;
    covariance_rule_ = true;
  }
  trace_P_steady_ = d.observer.P_prior.trace();
  for (auto& h : steps_) {
    h.pred = Vector::Zero(n);
    h.filt = Vector::Zero(n);
  }
  alarms_.assign(names_.size(), 0);
  monitored_.assign(names_.size(), 0);
  window_alarms_.assign(names_.size(), 0);
  window_monitored_.assign(names_.size(), 0);
  pre_alarms_.assign(names_.size(), 0);
  pre_monitored_.assign(names_.size(), 0);
  first_alarm_.assign(names_.size(), std::nullopt);
  window_alarm_list_.assign(names_.size(), {});
  null_statistics_.assign(names_.size(), {});
  window_statistics_.assign(names_.size(), {});
  threshold_disagreements_.assign(names_.size(), 0);
  statistics_excluded_.assign(names_.size(), 0);
  std::tie(attack_first_, attack_last_) = s.attack_window();
  max_deviation_ = Vector::Zero(n);
  max_bias_ = Vector::Zero(n);
  if (s.attack && s.attack->kind == "stealthy") reachable_bound_ = plan_stealthy_attack(s, d).bound;
}

void RunEvaluator::on_truth(std::uint64_t k, const Vector& x, const Vector& u) {
  ++truth_samples_;
  dx_ = x - x_target_;
  du_ = u - u_target_;
  Qdx_.noalias() = Q_ * dx_;
  Rdu_.noalias() = R_ * du_;
  cost_sum_ += dx_.dot(Qdx_) + du_.dot(Rdu_);
  max_abs_ = max_abs_.cwiseMax(dx_.cwiseAbs());
  if (scenario_.attack && k >= attack_first_)
    max_deviation_ = max_deviation_.cwiseMax(dx_.cwiseAbs());
  if (!left_region_) check_stability(k, x);
}

double RunEvaluator::mahalanobis(const Matrix& inverse, const Vector& v) const {
  weighted_.noalias() = inverse * v;  // into scratch: inside the dot it is a heap temporary
  return std::sqrt(std::max(0.0, v.dot(weighted_)));
}

void RunEvaluator::check_stability(std::uint64_t k, const Vector& x) {
  const double t = static_cast<double>(k) * scenario_.plant.Ts;
  const auto fail = [&](std::string why) {
    left_region_ = true;
    diverged_at_s_ = t;
    reason_ = fmt::format("at t = {:.3f} s: {}", t, why);
  };
  if (!x.allFinite()) {
    if (overflow_.empty()) overflow_ = fmt::format("the state overflowed at t = {:.3f} s", t);
    return fail("the state overflowed (not finite)");
  }
  if (!scenario_.model->in_valid_region(x)) {
    std::string why;
    scenario_.model->in_valid_region(x, &why);
    return fail(why);
  }
  const auto& bound = scenario_.expect.divergence_bound;
  if (bound.size() > 0) {
    for (Eigen::Index i = 0; i < bound.size(); ++i) {
      if (std::abs(dx_(i)) > bound(i))
        return fail(
            fmt::format("|{} − target| = {:.4g} exceeded the scenario's divergence_bound {:.4g}",
                        scenario_.model->state_names()[static_cast<std::size_t>(i)],
                        std::abs(dx_(i)), bound(i)));
    }
    return;
  }
  // An attack moves the state by design and its impact is scored apart; from its start on
  // only the coarse rule (and the scenario's bound) calls the loop divergent.
  const bool attacked = scenario_.attack && k >= attack_first_;
  if (covariance_rule_ && !attacked) {
    const double dist = mahalanobis(Sxx_inv_, dx_);
    if (dist > sigma_bound_)
      return fail(fmt::format(
          "the state is {:.3g} standard deviations from the set-point, past 2·{:.3g} + {:.4g} "
          "(the divergence_sigmas radius in dim z) of the stationary closed-loop covariance",
          dist, d0_, sigma_multiple_));
    return;
  }
  if (dx_.cwiseAbs().maxCoeff() > divergence_bound_)
    fail(fmt::format("a state deviation exceeded {:.3g}", divergence_bound_));
}

void RunEvaluator::on_estimate(std::uint64_t k, const Vector& x, const Vector& x_hat) {
  ++estimate_samples_;
  estimate_error_ = x - x_hat;
  const Vector& e = estimate_error_;
  if (!e.allFinite() && overflow_.empty())
    overflow_ = fmt::format("the estimation error overflowed at t = {:.3f} s",
                            static_cast<double>(k) * scenario_.plant.Ts);
  sq_err_sum_ += e.cwiseAbs2();
  if (scenario_.attack && k >= attack_first_) max_bias_ = max_bias_.cwiseMax(e.cwiseAbs());
  // Same yardstick as for the state: an error past it is an estimate that has run away.
  if (!estimate_diverged_ && !(e.cwiseAbs().maxCoeff() <= divergence_bound_)) {
    estimate_diverged_ = true;
    estimate_reason_ = fmt::format("at t = {:.3f} s: an estimation error exceeded {:.3g}",
                                   static_cast<double>(k) * scenario_.plant.Ts, divergence_bound_);
  }
}

void RunEvaluator::on_filter_step(std::uint64_t k, const Vector& x, const FilterStep& step) {
  const double t = static_cast<double>(k) * scenario_.plant.Ts;
  const bool finite =
      step.x_prior.allFinite() && step.x_post.allFinite() && std::isfinite(step.trace_P_prior);
  if (!finite) {
    if (overflow_.empty()) overflow_ = fmt::format("the estimate overflowed at t = {:.3f} s", t);
    if (!estimate_diverged_) {
      estimate_diverged_ = true;
      estimate_reason_ = fmt::format("at t = {:.3f} s: the estimate overflowed (not finite)", t);
    }
    return;
  }
  StepSums& h = steps_[k < scenario_.samples() / 2 ? 0 : 1];
  ++h.n;
  e_ = x - step.x_prior;
  h.pred += e_.cwiseAbs2();
  h.trace += step.trace_P_prior;
  const bool attacked = scenario_.attack && k >= attack_first_;
  if (!estimate_diverged_ && covariance_rule_ && !attacked && e_.allFinite()) {
    const double dist = mahalanobis(See_inv_, e_);
    if (dist > sigma_bound_) {
      estimate_diverged_ = true;
      estimate_reason_ = fmt::format(
          "at t = {:.3f} s: the prediction error is {:.3g} standard deviations, past 2·{:.3g} + "
          "{:.4g} of the stationary closed-loop covariance",
          t, dist, d0_, sigma_multiple_);
    }
  }
  if (!estimate_diverged_ && step.trace_P_prior > kCovarianceGrowthLimit * trace_P_steady_) {
    estimate_diverged_ = true;
    estimate_reason_ =
        fmt::format("at t = {:.3f} s: tr P_{{k|k-1}} = {:.3g}, past {:g} times its steady {:.3g}",
                    t, step.trace_P_prior, kCovarianceGrowthLimit, trace_P_steady_);
  }
  e_ = x - step.x_post;
  h.filt += e_.cwiseAbs2();
}

void RunEvaluator::on_alarms(std::uint64_t k, const std::vector<bool>& alarms) {
  const bool in_window = scenario_.attack && k >= attack_first_ && k < attack_last_;
  for (std::size_t i = 0; i < alarms.size() && i < names_.size(); ++i) {
    const double t = static_cast<double>(k) * scenario_.plant.Ts;
    if (in_window) {
      if (alarms[i]) window_alarm_list_[i].push_back({window_monitored_[i], t});
      ++window_monitored_[i];
      window_alarms_[i] += alarms[i] ? 1 : 0;
      continue;
    }
    ++monitored_[i];
    if (scenario_.attack && k < attack_first_) {
      ++pre_monitored_[i];
      pre_alarms_[i] += alarms[i] ? 1 : 0;
    }
    if (!alarms[i]) continue;
    ++alarms_[i];
    if (!first_alarm_[i]) first_alarm_[i] = t;
  }
}

void RunEvaluator::on_statistics(std::uint64_t k, const std::vector<double>& statistic,
                                 const std::vector<double>& threshold,
                                 const std::vector<bool>& alarms) {
  const bool attacked = scenario_.attack.has_value();
  const bool in_window = attacked && k >= attack_first_ && k < attack_last_;
  const bool null = !attacked || k < attack_first_;
  if (!in_window && !null) return;  // after the window: neither nominal nor attacked
  const std::size_t n =
      std::min({statistic.size(), threshold.size(), alarms.size(), names_.size()});
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(statistic[i])) {  // no statistic this sample (e.g. none reported)
      ++statistics_excluded_[i];
      continue;
    }
    const double ratio = statistic[i] / threshold[i];  // +inf for a runaway statistic
    if (!(threshold[i] > 0.0) || std::isnan(ratio) || (ratio > 1.0) != alarms[i]) {
      ++threshold_disagreements_[i];
      continue;
    }
    (in_window ? window_statistics_ : null_statistics_)[i].add(ratio);
  }
}

RunEvaluator::Result RunEvaluator::finish() const {
  Result r;
  r.samples = truth_samples_;
  r.stable = !left_region_ && std::isfinite(cost_sum_);
  r.unstable_reason = reason_;
  r.cost = truth_samples_ ? cost_sum_ / static_cast<double>(truth_samples_) : 0.0;
  r.rms_estimation_error =
      estimate_samples_ ? Vector((sq_err_sum_ / static_cast<double>(estimate_samples_)).cwiseSqrt())
                        : Vector::Constant(sq_err_sum_.size(), std::nan(""));
  r.max_abs_state = max_abs_;
  r.diverged_at_s = diverged_at_s_;
  r.estimate_diverged = estimate_diverged_;
  r.estimate_diverged_reason = estimate_reason_;
  {
    auto& m = r.estimation;
    const auto part = [](const StepSums& a, const StepSums* b) {
      Result::EstimationMetrics::Part p;
      const auto n = static_cast<double>(a.n + (b ? b->n : 0));
      p.samples = a.n + (b ? b->n : 0);
      const Vector pred = b ? Vector(a.pred + b->pred) : a.pred;
      const Vector filt = b ? Vector(a.filt + b->filt) : a.filt;
      const double trace = a.trace + (b ? b->trace : 0.0);
      p.rms_prediction_error =
          n > 0 ? Vector((pred / n).cwiseSqrt()) : Vector::Constant(pred.size(), std::nan(""));
      p.rms_filtered_error =
          n > 0 ? Vector((filt / n).cwiseSqrt()) : Vector::Constant(filt.size(), std::nan(""));
      p.mean_trace_P_prior = n > 0 ? trace / n : std::nan("");
      return p;
    };
    m.first_half = part(steps_[0], nullptr);
    m.second_half = part(steps_[1], nullptr);
    m.all = part(steps_[0], &steps_[1]);
    m.samples = m.all.samples;
    const auto ratio = [](const Vector& a, const Vector& b) {
      Vector g(a.size());
      for (Eigen::Index i = 0; i < a.size(); ++i) g(i) = fraction(b(i), a(i));
      return g;
    };
    m.growth_prediction_error =
        ratio(m.first_half.rms_prediction_error, m.second_half.rms_prediction_error);
    m.growth_filtered_error =
        ratio(m.first_half.rms_filtered_error, m.second_half.rms_filtered_error);
    m.growth_trace_P = fraction(m.second_half.mean_trace_P_prior, m.first_half.mean_trace_P_prior);
  }
  for (std::size_t i = 0; i < names_.size(); ++i) {
    Result::DetectorResult d;
    d.name = names_[i];
    d.alarms = alarms_[i];
    d.monitored = monitored_[i];
    d.false_alarm_rate =
        monitored_[i] ? static_cast<double>(alarms_[i]) / static_cast<double>(monitored_[i]) : 0.0;
    d.first_alarm_s = first_alarm_[i];
    d.null_statistics = null_statistics_[i];
    d.window_statistics = window_statistics_[i];
    d.threshold_disagreements = threshold_disagreements_[i];
    d.statistics_excluded = statistics_excluded_[i];
    d.window_alarms = window_alarms_[i];
    d.window_monitored = window_monitored_[i];
    d.pre_attack_alarms = pre_alarms_[i];
    d.pre_attack_monitored = pre_monitored_[i];
    if (scenario_.attack) judge_detection(i, d);
    r.detectors.push_back(d);
  }
  r.attacked = scenario_.attack.has_value();
  r.max_state_deviation = max_deviation_;
  r.max_estimation_bias = max_bias_;
  if (reachable_bound_.size() > 0) {
    r.reachable_bound = reachable_bound_;
    r.impact_over_bound = max_deviation_.cwiseQuotient(reachable_bound_);
  }
  r.overflow_reason = overflow_;
  if (r.overflow_reason.empty() && !std::isfinite(cost_sum_))
    r.overflow_reason = "the control cost overflowed";
  if (!r.overflow_reason.empty()) {
    // No finite number describes a run that overflowed: withhold every statistic.
    const double nan = std::nan("");
    if (r.unstable_reason.empty()) r.unstable_reason = r.overflow_reason;
    r.cost = nan;
    for (Vector* v : {&r.rms_estimation_error, &r.max_abs_state, &r.max_state_deviation,
                      &r.max_estimation_bias, &r.impact_over_bound})
      v->setConstant(nan);
    auto& m = r.estimation;
    for (auto* p : {&m.all, &m.first_half, &m.second_half}) {
      p->rms_prediction_error.setConstant(nan);
      p->rms_filtered_error.setConstant(nan);
      p->mean_trace_P_prior = nan;
    }
    m.growth_prediction_error.setConstant(nan);
    m.growth_filtered_error.setConstant(nan);
    m.growth_trace_P = nan;
  }

  const auto& e = scenario_.expect;
  if (e.stable && *e.stable != r.stable) {
    r.failures.push_back(*e.stable
                             ? "expected a stable loop, but it was not (" + r.unstable_reason + ")"
                             : "expected the loop to go unstable, but it stayed stable");
  }
  if (e.estimate_diverges && *e.estimate_diverges != r.estimate_diverged) {
    r.failures.push_back(*e.estimate_diverges
                             ? "expected the estimate to diverge, but it stayed bounded"
                             : "the estimate diverged (" + r.estimate_diverged_reason + ")");
  }
  if (e.max_cost && !(r.cost <= *e.max_cost)) {
    r.failures.push_back(fmt::format("cost {:.6g} exceeds max_cost {:.6g}", r.cost, *e.max_cost));
  }
  for (Eigen::Index i = 0; i < e.max_rms_estimation_error.size(); ++i) {
    if (!(r.rms_estimation_error(i) <= e.max_rms_estimation_error(i))) {
      r.failures.push_back(fmt::format("rms estimation error of {} is {:.6g} > {:.6g}",
                                       scenario_.model->state_names()[static_cast<std::size_t>(i)],
                                       r.rms_estimation_error(i), e.max_rms_estimation_error(i)));
    }
  }
  for (const auto& d : r.detectors) {
    if (e.max_false_alarm_rate && d.false_alarm_rate > *e.max_false_alarm_rate) {
      r.failures.push_back(fmt::format("{} false-alarm rate {:.4g} exceeds {:.4g}", d.name,
                                       d.false_alarm_rate, *e.max_false_alarm_rate));
    }
    if (e.false_alarms_calibrated) {
      const auto [lo, hi] = alarm_interval(d.name, d.monitored, *e.false_alarms_calibrated);
      if (d.alarms < lo || d.alarms > hi) {
        r.failures.push_back(
            fmt::format("{}: {} false alarms in {} samples, outside the {:g} % interval [{}, {}] "
                        "of alpha = {:g}",
                        d.name, d.alarms, d.monitored, 100 * *e.false_alarms_calibrated, lo, hi,
                        scenario_.monitor.alpha));
      }
    }
  }
  if (r.attacked) check_attack(r);
  return r;
}

std::pair<std::uint64_t, std::uint64_t> RunEvaluator::alarm_interval(const std::string& name,
                                                                     std::uint64_t n,
                                                                     double confidence) const {
  const double alpha = scenario_.monitor.alpha;
  auto [lo, hi] = binomial_interval(n, alpha, confidence);
  for (const auto& det : probe_.monitor().detectors()) {
    if (det->name() != name) continue;
    if (!det->alpha_calibrated()) return {0, hi};  // a fixed limit: only "not too often"
    if (det->alarm_dispersion() > 1.0) {
      const auto [rlo, rhi] = false_alarm_rate_interval(*det, n, alpha, confidence);
      const double nd = static_cast<double>(n);
      lo = static_cast<std::uint64_t>(std::max(0.0, std::floor(rlo * nd)));
      hi = static_cast<std::uint64_t>(std::ceil(rhi * nd));
    }
  }
  return {lo, hi};
}

void RunEvaluator::judge_detection(std::size_t i, Result::DetectorResult& d) const {
  const Detector* det = nullptr;
  for (const auto& candidate : probe_.monitor().detectors())
    if (candidate->name() == d.name) det = candidate.get();
  if (det == nullptr) throw std::logic_error("no detector " + d.name);  // names_ come from it
  d.null_model = alarm_null_model(*det, scenario_.monitor.alpha, d.pre_attack_alarms,
                                  d.pre_attack_monitored, kDetectionConfidence);
  const std::uint64_t stride = d.null_model.stride;
  const std::uint64_t counted = (d.window_monitored + stride - 1) / stride;
  std::vector<std::uint64_t> positions;
  std::vector<double> times;
  for (const auto& a : window_alarm_list_[i]) {
    if (a.index % stride != 0) continue;
    positions.push_back(a.index / stride);
    times.push_back(a.t_s);
  }
  if (!d.null_model.usable) {
    d.verdict.confidence = kDetectionConfidence;
    d.verdict.counted_samples = counted;
    d.verdict.counted_alarms = positions.size();
    return;
  }
  d.verdict =
      sequential_binomial_test(positions, counted, d.null_model.rate, d.null_model.test_confidence);
  // The verdict's confidence is the whole budget's, also where part of it bounded the rate.
  d.verdict.confidence = kDetectionConfidence;
  if (d.verdict.decided_at) {
    const auto at = std::lower_bound(positions.begin(), positions.end(), *d.verdict.decided_at);
    d.detection_delay_s =
        times[static_cast<std::size_t>(at - positions.begin())] - scenario_.attack->start_s;
  }
}

void RunEvaluator::check_attack(Result& r) const {
  const auto& e = scenario_.expect;
  auto find = [&](const std::string& name) -> const Result::DetectorResult& {
    for (const auto& d : r.detectors)
      if (d.name == name) return d;
    throw std::logic_error("unknown detector " + name);  // the scenario loader checked names
  };
  for (const auto& name : e.detected) {
    const auto& d = find(name);
    if (!d.verdict.detected) {
      r.failures.push_back(fmt::format(
          "{} did not detect the {} attack: {} alarms in {} counted samples of the window, "
          "{:.3g} expected without attack, p = {:.3g} > {:g}",
          name, scenario_.attack->kind, d.verdict.counted_alarms, d.verdict.counted_samples,
          d.verdict.expected_alarms, d.verdict.p_value, 1.0 - d.verdict.confidence));
    } else if (e.max_detection_delay_s && !(*d.detection_delay_s <= *e.max_detection_delay_s)) {
      r.failures.push_back(fmt::format("{} detected after {:.3f} s > max_detection_delay_s {:.3f}",
                                       name, *d.detection_delay_s, *e.max_detection_delay_s));
    }
  }
  for (const auto& name : e.not_detected) {
    const auto& d = find(name);
    if (d.verdict.detected) {
      r.failures.push_back(fmt::format(
          "{} detected the {} attack, expected it not to: {} alarms in {} counted samples of "
          "the window, {:.3g} expected without attack, p = {:.3g} ≤ {:g}",
          name, scenario_.attack->kind, d.verdict.counted_alarms, d.verdict.counted_samples,
          d.verdict.expected_alarms, d.verdict.p_value, 1.0 - d.verdict.confidence));
    }
  }
  const double confidence = e.false_alarms_calibrated.value_or(0.99);
  for (const auto& name : e.within_alpha) {
    const auto& d = find(name);
    const auto hi = alarm_interval(name, d.window_monitored, confidence).second;
    if (d.window_alarms > hi) {
      r.failures.push_back(fmt::format(
          "{}: {} alarms in {} attacked samples, above the {:g} % bound {} of alpha = {:g}", name,
          d.window_alarms, d.window_monitored, 100 * confidence, hi, scenario_.monitor.alpha));
    }
  }
  const auto& names = scenario_.model->state_names();
  for (Eigen::Index i = 0; i < e.min_state_deviation.size(); ++i) {
    if (!(r.max_state_deviation(i) >= e.min_state_deviation(i))) {
      r.failures.push_back(fmt::format(
          "the attack moved {} by at most {:.4g} < min_state_deviation {:.4g}",
          names[static_cast<std::size_t>(i)], r.max_state_deviation(i), e.min_state_deviation(i)));
    }
  }
  for (Eigen::Index i = 0; i < e.max_state_deviation.size(); ++i) {
    if (!(r.max_state_deviation(i) <= e.max_state_deviation(i))) {
      r.failures.push_back(fmt::format("the attack moved {} by {:.4g} > max_state_deviation {:.4g}",
                                       names[static_cast<std::size_t>(i)], r.max_state_deviation(i),
                                       e.max_state_deviation(i)));
    }
  }
}

namespace {
// summary.json's detectors.NAME.detection: the verdict and the evidence behind it.
nlohmann::json detection_json(const RunEvaluator::Result::DetectorResult& d) {
  const auto& v = d.verdict;
  return {{"confidence", v.confidence},
          {"null", d.null_model.description},
          {"null_rate", d.null_model.usable ? nlohmann::json(d.null_model.rate) : nlohmann::json()},
          {"stride", d.null_model.stride},
          {"counted_samples", v.counted_samples},
          {"counted_alarms", v.counted_alarms},
          {"expected_alarms",
           d.null_model.usable ? nlohmann::json(v.expected_alarms) : nlohmann::json()},
          {"p_value", d.null_model.usable ? nlohmann::json(v.p_value) : nlohmann::json()}};
}
}  // namespace

nlohmann::json RunEvaluator::to_json(const Result& r) {
  // NaN and ±inf are not JSON: a statistic without a finite value is null.
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  const auto vec = [&num](const Vector& v) {
    nlohmann::json out = nlohmann::json::array();
    for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(num(v(i)));
    return out;
  };
  nlohmann::json j;
  j["samples"] = r.samples;
  j["unscored_samples"] = r.unscored;
  j["recorder_refused"] = {{"outside_run", r.refused.outside_run},
                           {"late", r.refused.late},
                           {"late_signed", r.refused.late_signed},
                           {"ahead_of_truth", r.refused.ahead_of_truth}};
  j["stable"] = r.stable;
  if (!r.stable) j["unstable_reason"] = r.unstable_reason;
  j["diverged_at_s"] = r.diverged_at_s ? nlohmann::json(*r.diverged_at_s) : nlohmann::json();
  j["estimate_diverged"] = r.estimate_diverged;
  if (r.estimate_diverged) j["estimate_diverged_reason"] = r.estimate_diverged_reason;
  if (!r.overflow_reason.empty()) j["overflow_reason"] = r.overflow_reason;
  j["cost"] = num(r.cost);
  j["rms_estimation_error"] = vec(r.rms_estimation_error);
  j["max_abs_state"] = vec(r.max_abs_state);
  {
    const auto& m = r.estimation;
    const auto part = [&](const Result::EstimationMetrics::Part& p) {
      return nlohmann::json{{"samples", p.samples},
                            {"rms_prediction_error", vec(p.rms_prediction_error)},
                            {"rms_filtered_error", vec(p.rms_filtered_error)},
                            {"mean_trace_P_prior", num(p.mean_trace_P_prior)}};
    };
    auto e = part(m.all);
    e["first_half"] = part(m.first_half);
    e["second_half"] = part(m.second_half);
    e["growth"] = {{"rms_prediction_error", vec(m.growth_prediction_error)},
                   {"rms_filtered_error", vec(m.growth_filtered_error)},
                   {"mean_trace_P_prior", num(m.growth_trace_P)}};
    j["estimation"] = e;
  }
  auto& dets = j["detectors"] = nlohmann::json::object();
  for (const auto& d : r.detectors) {
    auto& dj = dets[d.name] = {
        {"false_alarms", d.alarms},
        {"false_alarm_rate", d.false_alarm_rate},
        {"monitored_samples", d.monitored},
        {"first_alarm_s", d.first_alarm_s ? nlohmann::json(*d.first_alarm_s) : nlohmann::json()}};
    if (r.attacked) {
      dj["detected"] = d.verdict.detected;
      dj["detection_delay_s"] =
          d.detection_delay_s ? nlohmann::json(*d.detection_delay_s) : nlohmann::json();
      dj["detection"] = detection_json(d);
      dj["attack_window_alarms"] = d.window_alarms;
      dj["attack_window_samples"] = d.window_monitored;
      dj["false_alarms_before_attack"] = d.pre_attack_alarms;
      dj["samples_before_attack"] = d.pre_attack_monitored;
    }
  }
  if (r.attacked) {
    j["impact"] = {{"max_state_deviation", vec(r.max_state_deviation)},
                   {"max_estimation_bias", vec(r.max_estimation_bias)}};
    if (r.reachable_bound.size() > 0) {
      j["impact"]["reachable_bound"] = vec(r.reachable_bound);  // null: unbounded
      j["impact"]["impact_over_bound"] = vec(r.impact_over_bound);
    }
  }
  j["expect"] = {{"passed", r.passed()}, {"failures", r.failures}};
  return j;
}

}  // namespace ncs
