// One recorder for both modes: `ncs sim` and `ncs run` feed it the same sample events
// (truth, the measurement as received, estimate, residual report, command), and it
// writes timeseries.csv and scores the run with one RunEvaluator. Same files, same
// columns, same meaning, whichever mode ran.
#pragma once

#include <cstdint>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "ncs/core/samples.hpp"
#include "ncs/launch/csv_row_writer.hpp"
#include "ncs/launch/evaluation.hpp"

namespace ncs {

class RunRecorder {
 public:
  /// `window`: rows kept before a row is scored and written (late messages within it
  /// still count); 0 keeps the whole run. `csv`: where timeseries.csv goes (null: none).
  /// Only the plant's truth moves the window: the loop's links are unauthenticated, and a
  /// forged index far ahead would otherwise score rows before their messages arrived.
  RunRecorder(const Scenario& scenario, const SystemDesign& design, std::ostream* csv,
              std::size_t window);

  /// The window `scenario` needs: rows for kLateS of scenario time plus every delay its
  /// links and attack configure (jitter at 50 scales), plus the estimator's last filter
  /// steps of a gap (Estimator::kMaxRecordedSteps, reported when the gap ends), plus
  /// kLeadRows ahead of the newest truth; at most the whole run (a cart-pole row is about
  /// 0.8 kB).
  static std::size_t window_for(const Scenario& scenario);
  /// Lateness beyond the configured delays that a message may have and still count [s]:
  /// scheduling stalls in `ncs run`, queues behind a rate cap.
  static constexpr double kLateS = 10.0;
  /// Rows kept ahead of the newest truth: other channels may overtake the truth channel.
  static constexpr std::size_t kLeadRows = 1024;
  ~RunRecorder();
  RunRecorder(const RunRecorder&) = delete;
  RunRecorder& operator=(const RunRecorder&) = delete;

  /// The estimates reach this recorder over real sockets (`ncs run`), which drop datagrams
  /// the scenario's impairments do not configure: the coverage bound on heard estimates,
  /// exact for virtual links, is then not a verdict (a silent estimator is caught by its
  /// missing heartbeats instead).
  void estimates_heard_over_real_transports() { real_transports_ = true; }

  /// The plant's truth at t_k: x_k, the input over [t_{k−1}, t_k), the genuine y_k.
  void on_truth(const TruthSample& truth);
  /// The measurement as it reached the estimator's side of the sensor link (after
  /// impairments and any attacker); the first copy of each k counts.
  void on_received(const SensorSample& sample);
  void on_estimate(const EstimateSample& estimate);
  void on_residual(const ResidualReport& report);
  /// The estimator's filter step for sample k (measured or bridged); the first copy counts.
  void on_filter_step(const FilterStep& step);
  /// A command as the controller sent it (before any attacker).
  void on_command(const ActuationSample& command);

  /// Scores and writes what is left; call once, at the end. Every row is on the stream
  /// when it returns (written on a thread of its own until then: do not touch the stream).
  RunEvaluator::Result finish();

  /// Messages the recorder refused (also in finish()'s result).
  const RunEvaluator::Result::RecorderRefusals& refused() const { return refused_; }
  /// Samples without the truth of k and k + 1 (not in the cost or the state metrics).
  std::uint64_t unscored() const { return unscored_; }

  /// The CSV header: `t [s]`, `k`, then per state `x.NAME`, `xhat.NAME` (x̂_{k|k} as the
  /// estimate link delivered it), `xpred.NAME` (x̂_{k|k−1}, the filter's step), then
  /// `trace_P_pred` (tr P_{k|k−1}), per output
  /// `y.NAME` (genuine), `y_rx.NAME` (received), `r.NAME`, per input `u_cmd.NAME` (sent),
  /// `u.NAME` (applied over [t_k, t_{k+1})), per detector `D.stat`, `D.threshold`,
  /// `D.alarm`, and `attack_active`. NAME carries the unit, e.g. `x.theta [rad]`.
  static std::string csv_header(const Scenario& scenario,
                                const std::vector<std::string>& detectors);

 private:
  struct Row {
    std::uint64_t k = ~0ull;
    bool truth = false, received = false, estimated = false, residual = false, commanded = false;
    bool stepped = false;
    bool has_innovation = false;  // r holds one (it keeps its buffer when a report has none)
    Vector x, u_before, y, y_rx, x_hat, r, u_cmd;
    FilterStep step;
    std::vector<double> stat, threshold;
    std::vector<bool> alarm;
  };
  /// Who a message is from: the plant's truth moves the window; a late message from a
  /// signed sender (the estimator's residuals and filter steps) fails [expect], since its
  /// alarms were scored without it; the loop's links are anyone's.
  enum class Sender { kPlantTruth, kSigned, kUnsigned };
  /// The row of sample k (for truth, scoring the rows that fall out of the window first);
  /// null, counted, for a k outside the run, already scored, or ahead of the window.
  Row* row(std::uint64_t k, Sender from);
  void score_through(std::uint64_t last);
  void score(const Row& r, const Row* next);
  void write(const Row& r, const Row* next);
  /// [expect] fails when fewer samples were scored, or fewer estimates heard, than the
  /// configured impairments explain (docs/design.md, "Scoring what was seen").
  void check_coverage(RunEvaluator::Result& r) const;

  const Scenario& scenario_;
  std::ostream* csv_;
  std::vector<std::string> names_;
  RunEvaluator eval_;
  std::uint64_t samples_;  // N: rows 0..N−1 are scored; truth N closes row N − 1
  std::vector<Row> rows_;  // ring of rows: the first size_, indexed k mod size_
  std::uint64_t size_ = 0;
  // The rows of the thread's last recorder, buffers and all: a campaign runs thousands of
  // recorders per thread, and fresh rows cost a dozen allocations a sample.
  static thread_local std::vector<Row> spare_rows_;
  std::uint64_t next_ = 0;  // the oldest row not yet scored
  std::uint64_t lead_ = 0;  // rows kept ahead of the newest truth
  std::uint64_t attack_first_ = 0, attack_last_ = 0;
  bool attacked_ = false;
  RunEvaluator::Result::RecorderRefusals refused_;
  std::uint64_t unscored_ = 0;
  std::uint64_t estimated_ = 0;             // scored samples with an estimate heard
  std::unique_ptr<CsvRowWriter> rows_out_;  // csv_'s rows, formatted on a thread of their own
  bool real_transports_ = false;
};

}  // namespace ncs
