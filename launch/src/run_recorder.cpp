#include "ncs/launch/run_recorder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>

#include "ncs/estimator/estimator.hpp"
#include "ncs/estimator/residual_monitor.hpp"

namespace ncs {

namespace {

void append(CsvRowWriter& out, const Vector& v, bool present, Eigen::Index size) {
  for (Eigen::Index i = 0; i < size; ++i) {
    if (present) {
      out.number(v(i));
    } else {
      out.empty();  // a lost sample is an empty cell
    }
  }
}

std::vector<std::string> detector_names(const Scenario& s, const SystemDesign& d) {
  std::vector<std::string> names;
  // The estimator's monitor, built as the estimator builds it (without the filter).
  const ResidualMonitor probe(s.monitor, d.discrete.p(), s.plant.Ts);
  for (const auto& det : probe.detectors()) names.push_back(det->name());
  return names;
}

// Coverage bounds: a correct run falls below them with probability about 1e-6, so a run
// that does fell short of what its configured impairments explain.
constexpr double kCoverageZ = 4.753;  // standard normal quantile of 1 − 1e-6

// A link's stationary loss probability and the extra variance per sample its burst
// (Gilbert–Elliott) chain adds to a count of losses: 2 πG πB Δ² λ / (1 − λ), λ = 1 − p − r
// the chain's second eigenvalue, Δ the loss difference between its states.
struct LinkLoss {
  double mean = 0.0, burst_variance = 0.0;
};
LinkLoss link_loss(const ImpairmentConfig& im) {
  if (!im.burst) return {im.loss, 0.0};
  const auto& ge = *im.burst;
  const double moves = ge.p_good_bad + ge.p_bad_good;
  if (moves <= 0.0) return {ge.loss_good, 0.0};  // stays in the good state it starts in
  const double bad = ge.p_good_bad / moves, good = 1.0 - bad;
  const double lambda = 1.0 - moves, delta = ge.loss_bad - ge.loss_good;
  const double extra =
      lambda > 0.0 ? 2.0 * good * bad * delta * delta * lambda / (1.0 - lambda) : 0.0;
  return {good * ge.loss_good + bad * ge.loss_bad, extra};
}

// True when only loss removes estimates: no reordering (a sample overtaken is dropped as
// stale), no rate cap (queues), and no attacker on the sensor link (it drops or forges).
bool estimates_lost_only_by_loss(const Scenario& s) {
  for (const LinkConfig* l : {&s.links.sensor, &s.links.estimate}) {
    const auto& im = l->impair;
    const bool jitter_reorders = im.jitter_s > 0.0 && !(im.jitter == JitterDistribution::kUniform &&
                                                        2.0 * im.jitter_s < s.plant.Ts);
    if (im.reorder > 0.0 || im.rate_bps > 0.0 || jitter_reorders) return false;
  }
  return !(s.attack && s.attack->on_sensor_link());
}

}  // namespace

std::string RunRecorder::csv_header(const Scenario& s, const std::vector<std::string>& detectors) {
  std::string h = "t [s],k";
  const auto columns = [&h](const char* prefix, const std::vector<std::string>& names) {
    for (const auto& n : names) fmt::format_to(std::back_inserter(h), ",{}.{}", prefix, n);
  };
  const auto states = s.model->state_names(), outputs = s.model->output_names(),
             inputs = s.model->input_names();
  columns("x", states);
  columns("xhat", states);
  columns("xpred", states);
  h += ",trace_P_pred";
  columns("y", outputs);
  columns("y_rx", outputs);
  columns("r", outputs);
  columns("u_cmd", inputs);
  columns("u", inputs);
  for (const auto& d : detectors)
    fmt::format_to(std::back_inserter(h), ",{0}.stat,{0}.threshold,{0}.alarm", d);
  h += ",attack_active";
  return h;
}

RunRecorder::RunRecorder(const Scenario& s, const SystemDesign& d, std::ostream* csv,
                         std::size_t window)
    : scenario_(s),
      csv_(csv),
      names_(detector_names(s, d)),
      eval_(s, d, names_),
      samples_(s.samples()) {
  // Row N is kept too: its truth closes the interval of row N − 1.
  const std::uint64_t all = samples_ + 1;
  rows_.swap(spare_rows_);
  // The ring is the first size_ rows. A longer spare keeps its tail for the thread's next
  // recorder: shrinking would free rows (a dozen buffers each) that a longer run after it
  // allocates again, one row per sample until its ring is full.
  size_ = window == 0 ? all : std::min<std::uint64_t>(window, all);
  if (rows_.size() < size_) rows_.resize(static_cast<std::size_t>(size_));
  for (std::size_t i = 0; i < size_; ++i) rows_[i].k = ~0ull;  // a spare row's k is another run's
  // A ring that holds the whole run never moves; a smaller one keeps room ahead of truth.
  lead_ = size_ >= all ? 0 : std::min<std::uint64_t>(kLeadRows, size_ / 4);
  attacked_ = s.attack.has_value();
  std::tie(attack_first_, attack_last_) = s.attack_window();
  if (csv_) {
    *csv_ << csv_header(s, names_) << '\n';
    rows_out_ = std::make_unique<CsvRowWriter>(*csv_);
  }
}

thread_local std::vector<RunRecorder::Row> RunRecorder::spare_rows_;

RunRecorder::~RunRecorder() {
  if (spare_rows_.empty()) spare_rows_.swap(rows_);
}

std::size_t RunRecorder::window_for(const Scenario& s) {
  double late_s = kLateS;
  for (const LinkConfig* l : {&s.links.sensor, &s.links.estimate, &s.links.actuation})
    late_s += l->impair.delay_s + 50.0 * l->impair.jitter_s;
  if (s.attack) late_s += s.attack->delay_s;
  // A gap's filter steps come when it ends: the oldest reported is that many samples late.
  const double rows = std::ceil(late_s / s.plant.Ts) +
                      static_cast<double>(Estimator::kMaxRecordedSteps + kLeadRows);
  const std::uint64_t all = s.samples() + 1;
  if (!(rows < static_cast<double>(all))) return static_cast<std::size_t>(all);
  return static_cast<std::size_t>(rows);
}

RunRecorder::Row* RunRecorder::row(std::uint64_t k, Sender from) {
  if (k > samples_) {
    ++refused_.outside_run;
    return nullptr;
  }
  if (k < next_) {
    ++refused_.late;
    if (from != Sender::kUnsigned) ++refused_.late_signed;
    return nullptr;
  }
  if (from == Sender::kPlantTruth) {
    // Make room: every row that would share a slot with k .. k + lead_ is older, and is
    // scored now.
    if (k + lead_ >= next_ + size_) score_through(k + lead_ - size_);
  } else if (k >= next_ + size_) {
    ++refused_.ahead_of_truth;
    return nullptr;
  }
  Row& r = rows_[static_cast<std::size_t>(k % size_)];
  if (r.k != k) {
    // The flags say what the row holds; its vectors keep their buffers for the next values.
    const auto n = static_cast<std::size_t>(names_.size());
    r.k = k;
    r.truth = r.received = r.estimated = r.residual = r.commanded = r.stepped = false;
    r.has_innovation = false;
    r.stat.assign(n, 0.0);
    r.threshold.assign(n, 0.0);
    r.alarm.assign(n, false);
  }
  return &r;
}

void RunRecorder::on_truth(const TruthSample& t) {
  Row* r = row(t.header.k, Sender::kPlantTruth);
  if (r == nullptr || r->truth) return;
  r->truth = true;
  r->x = t.x;
  r->u_before = t.u_applied;
  r->y = t.y;
}

void RunRecorder::on_received(const SensorSample& s) {
  Row* r = row(s.header.k, Sender::kUnsigned);
  if (r == nullptr || r->received) return;
  r->received = true;
  r->y_rx = s.y;
}

void RunRecorder::on_estimate(const EstimateSample& e) {
  Row* r = row(e.header.k, Sender::kUnsigned);
  if (r == nullptr || r->estimated) return;
  r->estimated = true;
  r->x_hat = e.x_hat;
}

void RunRecorder::on_residual(const ResidualReport& rep) {
  Row* r = row(rep.header.k, Sender::kSigned);
  if (r == nullptr || r->residual) return;
  r->residual = true;
  r->has_innovation = rep.r.size() > 0;
  if (r->has_innovation) r->r = rep.r;
  for (std::size_t j = 0; j < names_.size(); ++j) {
    r->stat[j] = std::nan("");
    for (const auto& d : rep.detectors) {
      if (d.name != names_[j]) continue;
      r->stat[j] = d.statistic;
      r->threshold[j] = d.threshold;
      r->alarm[j] = d.alarm;
    }
  }
}

void RunRecorder::on_filter_step(const FilterStep& step) {
  Row* r = row(step.header.k, Sender::kSigned);
  if (r == nullptr || r->stepped) return;
  r->stepped = true;
  r->step = step;
}

void RunRecorder::on_command(const ActuationSample& c) {
  Row* r = row(c.header.k, Sender::kUnsigned);
  if (r == nullptr || r->commanded) return;
  r->commanded = true;
  r->u_cmd = c.u;
}

void RunRecorder::score_through(std::uint64_t last) {
  for (; next_ <= last && next_ < samples_; ++next_) {
    Row& r = rows_[static_cast<std::size_t>(next_ % size_)];
    const Row& n = rows_[static_cast<std::size_t>((next_ + 1) % size_)];
    const Row* cur = r.k == next_ ? &r : nullptr;
    const Row* next = n.k == next_ + 1 && n.truth ? &n : nullptr;
    if (cur == nullptr) {
      ++unscored_;  // nothing at all was heard of this sample
      if (csv_) {
        Row empty;
        empty.k = next_;
        empty.stat.assign(names_.size(), 0.0);
        empty.threshold.assign(names_.size(), 0.0);
        empty.alarm.assign(names_.size(), false);
        write(empty, next);
      }
      continue;
    }
    score(*cur, next);
    if (csv_) write(*cur, next);
  }
}

void RunRecorder::score(const Row& r, const Row* next) {
  if (r.residual) {
    eval_.on_alarms(r.k, r.alarm);
    eval_.on_statistics(r.k, r.stat, r.threshold, r.alarm);
  }
  if (r.truth && r.stepped) eval_.on_filter_step(r.k, r.x, r.step);
  // Sample k is scored with the input applied over [t_k, t_{k+1}), which truth k+1 reports.
  if (!r.truth || next == nullptr) {
    ++unscored_;
    return;
  }
  eval_.on_truth(r.k, r.x, next->u_before);
  if (r.estimated) {
    eval_.on_estimate(r.k, r.x, r.x_hat);
    ++estimated_;
  }
}

void RunRecorder::write(const Row& r, const Row* next) {
  const auto& m = *scenario_.model;
  CsvRowWriter& out = *rows_out_;
  out.time(static_cast<double>(r.k) * scenario_.plant.Ts);
  out.count(r.k);
  append(out, r.x, r.truth, m.n());
  append(out, r.x_hat, r.estimated, m.n());
  append(out, r.step.x_prior, r.stepped, m.n());
  if (r.stepped) {
    out.number(r.step.trace_P_prior);
  } else {
    out.empty();
  }
  append(out, r.y, r.truth, m.p());
  append(out, r.y_rx, r.received, m.p());
  append(out, r.r, r.residual && r.has_innovation && r.r.size() == m.p(), m.p());
  append(out, r.u_cmd, r.commanded, m.m());
  append(out, next ? next->u_before : Vector(), next != nullptr, m.m());
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (r.residual) {
      out.number(r.stat[i]);
      out.number(r.threshold[i]);
      out.flag(r.alarm[i]);
    } else {
      out.empty();
      out.empty();
      out.empty();
    }
  }
  out.flag(attacked_ && r.k >= attack_first_ && r.k < attack_last_);
  out.end_row();
}

void RunRecorder::check_coverage(RunEvaluator::Result& r) const {
  // The estimator's alarms and the plant's truth were scored without these: a verdict on
  // them could be one the run did not earn.
  if (refused_.late_signed > 0)
    r.failures.push_back(fmt::format(
        "{} truth samples, residual reports or filter steps arrived after their sample was "
        "scored (the recorder keeps {} samples, {:.3g} s); the run was scored without them",
        refused_.late_signed, size_, static_cast<double>(size_) * scenario_.plant.Ts));
  // Truth travels plant → launcher on a channel no [links] impairment touches: configured
  // loss explains no unscored sample, so the tolerance is zero.
  if (unscored_ > 0)
    r.failures.push_back(fmt::format(
        "{} of {} samples were not scored (no truth heard for them); the truth channel is not "
        "impaired, so no configured loss explains them",
        unscored_, samples_));
  // An estimate crosses the sensor and the estimate link: each scored sample has one with
  // probability q = (1 − L_sensor)(1 − L_estimate). Fewer than the count's lower bound is
  // an estimator or listener that went silent. A runaway loop is judged on its runaway.
  if (real_transports_ || !r.stable || r.estimate_diverged ||
      !estimates_lost_only_by_loss(scenario_))
    return;
  const LinkLoss ls = link_loss(scenario_.links.sensor.impair),
                 le = link_loss(scenario_.links.estimate.impair);
  const double q = (1.0 - ls.mean) * (1.0 - le.mean);
  const double n = static_cast<double>(r.samples);
  const double sd = std::sqrt(n * (q * (1.0 - q) + ls.burst_variance + le.burst_variance));
  const double lower = std::max(0.0, std::floor(n * q - kCoverageZ * sd - 1e-9));
  if (static_cast<double>(estimated_) < lower)
    r.failures.push_back(fmt::format(
        "estimates heard for {} of {} scored samples, below the {:.0f} the links' configured "
        "loss explains (sensor {:.3g}, estimate {:.3g}; one-sided bound at 1e-6)",
        estimated_, r.samples, lower, ls.mean, le.mean));
}

RunEvaluator::Result RunRecorder::finish() {
  score_through(samples_);
  if (rows_out_) rows_out_->close();  // every row on the stream before the caller closes it
  RunEvaluator::Result r = eval_.finish();
  r.unscored = unscored_;
  r.refused = refused_;
  check_coverage(r);
  return r;
}

}  // namespace ncs
