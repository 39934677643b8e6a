#include "ncs/plant/plant_simulator.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "ncs/core/sample_clock.hpp"

namespace ncs {

PlantSimulator::PlantSimulator(std::shared_ptr<const PlantModel> model, const PlantConfig& config,
                               std::uint64_t seed)
    : model_(std::move(model)),
      cfg_(config),
      period_ns_(period_ns_of(config.Ts)),
      exact_(config.integrator == Integrator::kExact || model_->discrete()),
      process_rng_(seed, "plant.process_noise"),
      measurement_rng_(seed, "plant.measurement_noise"),
      process_noise_(config.W),
      measurement_noise_(config.V) {
  if (period_ns_ <= 0) throw std::invalid_argument("plant: Ts must be at least 1 ns");
  x_ = cfg_.x0;
  op_ = model_->operating_point();
  u_ = op_.u;
  u_integral_ = Vector::Zero(model_->m());
  const int n = model_->n();
  for (Vector* v : {&k1_, &k2_, &k3_, &k4_, &tmp_, &w_, &next_}) v->resize(n);
  v_.resize(model_->p());
  meas_.y.resize(model_->p());
  meas_.u_applied = u_;
  meas_.u_start = u_;
  meas_.u_end = u_;
  u_at_interval_start_ = u_;
}

bool PlantSimulator::apply(const Vector& u) {
  if (u.size() != model_->m()) {
    throw std::invalid_argument(
        fmt::format("plant: input has {} entries, expected {}", u.size(), model_->m()));
  }
  saturated_ = false;
  last_apply_ns_ = t_ns_;
  for (Eigen::Index i = 0; i < u.size(); ++i) {
    // A NaN command is not an input: keep holding the previous one (and flag it).
    const double ui = std::isnan(u(i)) ? u_(i) : u(i);
    const double clipped = std::clamp(ui, cfg_.u_min(i), cfg_.u_max(i));
    saturated_ |= clipped != ui || std::isnan(u(i));
    u_(i) = clipped;
  }
  return saturated_;
}

bool PlantSimulator::apply_command(std::uint64_t k, const Vector& u) {
  if (u.size() != model_->m()) {
    ++counters_.malformed;
    return false;
  }
  if (last_command_k_ && k <= *last_command_k_) {
    ++counters_.stale;
    return false;
  }
  last_command_k_ = k;
  last_command_ns_ = t_ns_;
  safe_ = false;
  ++counters_.applied;
  apply(u);
  return true;
}

void PlantSimulator::step_exact(double dt) {
  if (model_->discrete()) return;  // discrete models step in sample()
  const auto key = static_cast<std::int64_t>(std::llround(dt * 1e9));
  auto it = zoh_cache_.find(key);
  if (it == zoh_cache_.end()) {
    if (zoh_cache_.size() > 64) zoh_cache_.clear();  // irregular steps: keep it bounded
    const auto d = discretize_zoh(model_->linearization(), dt);
    it = zoh_cache_.emplace(key, std::make_pair(d.A, d.B)).first;
  }
  // Linear models are linearised about their operating point: step the deviation.
  tmp_ = x_ - op_.x;
  next_.noalias() = it->second.first * tmp_;
  du_ = u_ - op_.u;  // into scratch: inside the product it would be a heap temporary
  next_.noalias() += it->second.second * du_;
  x_ = next_ + op_.x;
}

void PlantSimulator::step_rk4(double dt) {
  const auto& f = *model_;
  f.dynamics(x_, u_, k1_);
  tmp_ = x_ + 0.5 * dt * k1_;
  f.dynamics(tmp_, u_, k2_);
  tmp_ = x_ + 0.5 * dt * k2_;
  f.dynamics(tmp_, u_, k3_);
  tmp_ = x_ + dt * k3_;
  f.dynamics(tmp_, u_, k4_);
  x_ += (dt / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
  f.project_state(x_);
}

void PlantSimulator::advance_to(std::int64_t t_ns) {
  if (t_ns < t_ns_) throw std::logic_error("plant: time went backwards");
  const std::int64_t span = t_ns - t_ns_;
  if (span == 0) return;
  u_integral_ += u_ * (static_cast<double>(span) * 1e-9);
  if (exact_) {
    step_exact(static_cast<double>(span) * 1e-9);
  } else {
    const std::int64_t h = std::max<std::int64_t>(1, period_ns_ / cfg_.substeps);
    std::int64_t t = t_ns_;
    while (t < t_ns) {
      // Stay on the sub-step grid so every interval integrates the same way.
      const std::int64_t next = std::min(t_ns, (t / h + 1) * h);
      step_rk4(static_cast<double>(next - t) * 1e-9);
      t = next;
    }
  }
  t_ns_ = t_ns;
}

const Measurement& PlantSimulator::sample() {
  const std::int64_t t_k = static_cast<std::int64_t>(k_) * period_ns_;
  if (t_ns_ != t_k) {
    throw std::logic_error(
        fmt::format("plant: sample {} taken at t = {} ns, expected {} ns", k_, t_ns_, t_k));
  }
  // The inputs that acted over [t_{k−1}, t_k), before a timeout below switches at t_k.
  meas_.u_start = u_at_interval_start_;
  meas_.u_end = u_;
  meas_.switch_ns = std::max(last_apply_ns_, interval_start_ns_);
  if (k_ > 0) {
    const double span = static_cast<double>(t_k - interval_start_ns_) * 1e-9;
    if (model_->discrete()) {
      meas_.u_applied = u_;
    } else {
      meas_.u_applied = u_integral_ / span;
    }
    if (model_->discrete()) {
      model_->dynamics(x_, u_, next_);
      x_ = next_;
    }
    if (!process_noise_.is_zero()) {
      process_noise_.sample(process_rng_, w_);
      x_ += w_;
      model_->project_state(x_);
    }
  }
  // No command for too long: hold the safe input until commands come back.
  const auto timeout_ns = static_cast<std::int64_t>(std::llround(cfg_.actuation_timeout_s * 1e9));
  if (timeout_ns > 0 && !safe_ && t_k - last_command_ns_ > timeout_ns) {
    safe_ = true;
    ++counters_.safe_input;
    apply(cfg_.safe_u);
  }
  model_->output(x_, u_, meas_.y);
  if (!measurement_noise_.is_zero()) {
    measurement_noise_.sample(measurement_rng_, v_);
    meas_.y += v_;
  }
  meas_.header.k = k_;
  meas_.header.t_ns = t_k;
  meas_.header.flags =
      (saturated_ ? kFlagSaturated : kFlagNone) | (safe_ ? kFlagSafeInput : kFlagNone);
  interval_start_ns_ = t_k;
  u_at_interval_start_ = u_;
  u_integral_.setZero();
  // The command for this sample has yet to come: until it does, u⁰ (or the safe input).
  if (cfg_.missing_command == MissingCommand::kZero) u_ = safe_ ? cfg_.safe_u : op_.u;
  ++k_;
  return meas_;
}

}  // namespace ncs
