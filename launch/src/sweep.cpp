#include "ncs/launch/sweep.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ostream.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include "ncs/core/system_design.hpp"
#include "ncs/launch/commands.hpp"
#include "ncs/launch/detection_verdict.hpp"
#include "ncs/launch/parallel_for.hpp"
#include "ncs/launch/roc.hpp"
#include "ncs/launch/run.hpp"
#include "ncs/launch/simulation.hpp"
#include "ncs/launch/version.hpp"
#include "ncs/transport/child_process.hpp"
#include "progress_line.hpp"

namespace ncs {

namespace fs = std::filesystem;

namespace {

// A campaign's files in its directory.
constexpr const char* kPlanFile = "sweep.json";
constexpr const char* kRunsFile = "runs.jsonl";
constexpr const char* kCellsFile = "cells.json";
constexpr const char* kCellsCsv = "cells.csv";
// A runs.jsonl line is a few kB; anything far beyond is not one of ours.
constexpr std::size_t kMaxRowBytes = 1 << 20;
constexpr double kConfidence = 0.95;
// Cells of one campaign: each is a scenario loaded up front.
constexpr std::uint64_t kMaxCells = 100000;
// Progress lines at most this often (the last one always).
constexpr auto kProgressInterval = std::chrono::milliseconds(500);

// Thrown for a campaign directory or file that is refused (exit 2), naming what.
struct SweepRefusal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }

template <class T>
T field(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw std::invalid_argument(fmt::format("{}: missing '{}'", where, key));
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw std::invalid_argument(fmt::format("{}: '{}' has the wrong type", where, key));
  }
}

// A member of an object, by reference: the histograms of a row are not copied to be read.
const nlohmann::json& member(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw std::invalid_argument(fmt::format("{}: missing '{}'", where, key));
  return j.at(key);
}

// A number or null (a statistic of a run that overflowed); nan for null.
double number_field(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw std::invalid_argument(fmt::format("{}: missing '{}'", where, key));
  const auto& v = j.at(key);
  if (v.is_null()) return std::nan("");
  if (!v.is_number())
    throw std::invalid_argument(fmt::format("{}: '{}' is not a number", where, key));
  return v.get<double>();
}

// One run as runs.jsonl holds it, validated field by field.
struct RunRow {
  std::uint64_t run = 0, cell = 0, seed = 0;
  bool passed = false, stable = false, attacked = false;
  double cost = 0.0;
  double mean_trace_P_prior = 0.0;          // nan where null
  std::vector<double> max_state_deviation;  // nan where null
  struct Detector {
    std::string name;
    std::uint64_t monitored = 0, alarms = 0, window_monitored = 0, window_alarms = 0;
    std::uint64_t pre_attack_monitored = 0, pre_attack_alarms = 0;
    std::uint64_t threshold_disagreements = 0, statistics_excluded = 0;
    bool detected = false;
    double delay_s = std::nan("");
    StatisticHistogram null_statistics, window_statistics;
  };
  std::vector<Detector> detectors;
  std::string line;  // its JSON text as runs.jsonl holds it, without the newline
};

nlohmann::json row_json(std::uint64_t run, std::uint64_t cell, std::uint64_t seed,
                        const RunEvaluator::Result& r) {
  nlohmann::json j;
  j["run"] = run;
  j["cell"] = cell;
  j["seed"] = seed;
  j["passed"] = r.passed();
  j["failures"] = r.failures;
  j["stable"] = r.stable;
  j["cost"] = number_or_null(r.cost);
  j["attacked"] = r.attacked;
  j["mean_trace_P_prior"] = number_or_null(r.estimation.all.mean_trace_P_prior);
  nlohmann::json dev = nlohmann::json::array();
  for (Eigen::Index i = 0; i < r.max_state_deviation.size(); ++i)
    dev.push_back(number_or_null(r.max_state_deviation(i)));
  j["max_state_deviation"] = dev;
  nlohmann::json dets = nlohmann::json::array();
  for (const auto& d : r.detectors) {
    dets.push_back(
        {{"name", d.name},
         {"monitored", d.monitored},
         {"alarms", d.alarms},
         {"window_monitored", d.window_monitored},
         {"window_alarms", d.window_alarms},
         {"pre_attack_monitored", d.pre_attack_monitored},
         {"pre_attack_alarms", d.pre_attack_alarms},
         {"detected", d.verdict.detected},
         {"delay_s", d.detection_delay_s ? number_or_null(*d.detection_delay_s) : nlohmann::json()},
         {"threshold_disagreements", d.threshold_disagreements},
         {"statistics_excluded", d.statistics_excluded},
         {"null_statistics", d.null_statistics.to_json()},
         {"window_statistics", d.window_statistics.to_json()}});
  }
  j["detectors"] = dets;
  return j;
}

// The keys a row and its detectors have; anything else is refused.
const std::set<std::string> kRowKeys = {"run",
                                        "cell",
                                        "seed",
                                        "passed",
                                        "failures",
                                        "stable",
                                        "cost",
                                        "attacked",
                                        "mean_trace_P_prior",
                                        "max_state_deviation",
                                        "detectors"};
const std::set<std::string> kDetectorKeys = {"name",
                                             "monitored",
                                             "alarms",
                                             "window_monitored",
                                             "window_alarms",
                                             "pre_attack_monitored",
                                             "pre_attack_alarms",
                                             "detected",
                                             "delay_s",
                                             "threshold_disagreements",
                                             "statistics_excluded",
                                             "null_statistics",
                                             "window_statistics"};
// Rows nest four deep ({row: {detectors: [{histogram: {bins: [[i, n]]}}]}}); deeper is not
// ours, and recursive copies of a deeply nested value would exhaust the stack.
constexpr int kMaxRowDepth = 8;

void refuse_unknown_keys(const nlohmann::json& j, const std::set<std::string>& keys,
                         const std::string& where) {
  if (!j.is_object()) throw std::invalid_argument(where + ": not an object");
  for (const auto& [k, v] : j.items())
    if (!keys.count(k)) throw std::invalid_argument(fmt::format("{}: unknown key '{}'", where, k));
}

nlohmann::json parse_row_text(std::string_view line) {
  return nlohmann::json::parse(line, [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxRowDepth) throw std::invalid_argument("nested deeper than a row");
    return true;
  });
}

RunRow parse_row(const nlohmann::json& j, const std::string& where) {
  refuse_unknown_keys(j, kRowKeys, where);
  RunRow r;
  r.run = field<std::uint64_t>(j, "run", where);
  r.cell = field<std::uint64_t>(j, "cell", where);
  r.seed = field<std::uint64_t>(j, "seed", where);
  r.passed = field<bool>(j, "passed", where);
  r.stable = field<bool>(j, "stable", where);
  r.attacked = field<bool>(j, "attacked", where);
  r.cost = number_field(j, "cost", where);
  {
    const auto& failures = member(j, "failures", where);
    if (!failures.is_array()) throw std::invalid_argument(where + ": 'failures' is not an array");
    for (const auto& f : failures)
      if (!f.is_string()) throw std::invalid_argument(where + ": 'failures' holds a non-string");
  }
  r.mean_trace_P_prior = number_field(j, "mean_trace_P_prior", where);
  const auto& dev = member(j, "max_state_deviation", where);
  if (!dev.is_array())
    throw std::invalid_argument(where + ": 'max_state_deviation' is not an array");
  for (const auto& v : dev) {
    if (!v.is_null() && !v.is_number())
      throw std::invalid_argument(where + ": 'max_state_deviation' holds a non-number");
    r.max_state_deviation.push_back(v.is_null() ? std::nan("") : v.get<double>());
  }
  const auto& dets = member(j, "detectors", where);
  if (!dets.is_array()) throw std::invalid_argument(where + ": 'detectors' is not an array");
  for (const auto& d : dets) {
    RunRow::Detector x;
    const std::string w = where + ": detector";
    refuse_unknown_keys(d, kDetectorKeys, w);
    x.name = field<std::string>(d, "name", w);
    x.monitored = field<std::uint64_t>(d, "monitored", w);
    x.alarms = field<std::uint64_t>(d, "alarms", w);
    x.window_monitored = field<std::uint64_t>(d, "window_monitored", w);
    x.window_alarms = field<std::uint64_t>(d, "window_alarms", w);
    x.pre_attack_monitored = field<std::uint64_t>(d, "pre_attack_monitored", w);
    x.pre_attack_alarms = field<std::uint64_t>(d, "pre_attack_alarms", w);
    if (x.alarms > x.monitored || x.window_alarms > x.window_monitored ||
        x.pre_attack_alarms > x.pre_attack_monitored)
      throw std::invalid_argument(fmt::format("{} {}: more alarms than samples", w, x.name));
    x.detected = field<bool>(d, "detected", w);
    x.delay_s = number_field(d, "delay_s", w);
    x.threshold_disagreements = field<std::uint64_t>(d, "threshold_disagreements", w);
    x.statistics_excluded = field<std::uint64_t>(d, "statistics_excluded", w);
    try {
      x.null_statistics = StatisticHistogram::from_json(member(d, "null_statistics", w));
      x.window_statistics = StatisticHistogram::from_json(member(d, "window_statistics", w));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("{} {}: {}", w, x.name, e.what()));
    }
    r.detectors.push_back(std::move(x));
  }
  return r;
}

// Linear-interpolation quantile (type 7) of sorted values.
double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::nan("");
  const double h = q * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

nlohmann::json interval_json(const MeanInterval& m) {
  return {{"mean", number_or_null(m.mean)}, {"ci95", number_or_null(m.half)}, {"n", m.n}};
}

nlohmann::json share_json(std::uint64_t k, std::uint64_t n) {
  const auto [lo, hi] = wilson_interval(k, n, kConfidence);
  return {{"count", k},
          {"of", n},
          {"share",
           n ? nlohmann::json(static_cast<double>(k) / static_cast<double>(n)) : nlohmann::json()},
          {"wilson95", {lo, hi}}};
}

// One cell's aggregates over its rows (all of one scenario, so the same detectors).
nlohmann::json aggregate_cell(const SweepPlan& plan, std::uint64_t cell,
                              const std::vector<const RunRow*>& rows, double alpha) {
  nlohmann::json c;
  c["cell"] = cell;
  nlohmann::json set = nlohmann::json::object();
  for (const auto& o : plan.cell_overrides(cell)) set[o.key] = o.value;
  c["set"] = set;
  std::uint64_t passed = 0, stable = 0;
  std::vector<double> cost, trace;
  for (const auto* r : rows) {
    passed += r->passed ? 1 : 0;
    stable += r->stable ? 1 : 0;
    if (std::isfinite(r->cost)) cost.push_back(r->cost);
    if (std::isfinite(r->mean_trace_P_prior)) trace.push_back(r->mean_trace_P_prior);
  }
  c["runs"] = rows.size();
  c["expectations_held"] = share_json(passed, rows.size());
  c["stable"] = share_json(stable, rows.size());
  c["cost"] = interval_json(mean_interval(cost, kConfidence));
  // The filter's mean tr P_{k|k−1} per run: Sinopoli's quantity under sensor loss.
  c["mean_trace_P_prior"] = interval_json(mean_interval(trace, kConfidence));
  c["alpha"] = alpha;
  if (rows.empty()) return c;
  const bool attacked = rows.front()->attacked;
  c["attacked"] = attacked;
  if (attacked) {
    nlohmann::json impact = nlohmann::json::array();
    for (std::size_t i = 0; i < rows.front()->max_state_deviation.size(); ++i) {
      std::vector<double> v;
      for (const auto* r : rows)
        if (i < r->max_state_deviation.size() && std::isfinite(r->max_state_deviation[i]))
          v.push_back(r->max_state_deviation[i]);
      impact.push_back(interval_json(mean_interval(v, kConfidence)));
    }
    c["max_state_deviation"] = impact;
  }
  nlohmann::json dets = nlohmann::json::array();
  for (std::size_t i = 0; i < rows.front()->detectors.size(); ++i) {
    const std::string& name = rows.front()->detectors[i].name;
    std::uint64_t detected = 0, alarms = 0, monitored = 0, disagreements = 0, excluded = 0;
    std::vector<double> delays, rates;
    StatisticHistogram null, window;
    for (const auto* r : rows) {
      const auto& d = r->detectors[i];
      detected += d.detected ? 1 : 0;
      if (d.detected && std::isfinite(d.delay_s)) delays.push_back(d.delay_s);
      // Nominal samples only: before the attack (after it, the loop is still recovering).
      const auto a = attacked ? d.pre_attack_alarms : d.alarms;
      const auto m = attacked ? d.pre_attack_monitored : d.monitored;
      alarms += a;
      monitored += m;
      if (m > 0) rates.push_back(static_cast<double>(a) / static_cast<double>(m));
      disagreements += d.threshold_disagreements;
      excluded += d.statistics_excluded;
      null += d.null_statistics;
      window += d.window_statistics;
    }
    std::sort(delays.begin(), delays.end());
    nlohmann::json d;
    d["name"] = name;
    // On nominal samples (all, or those before the attack): the pooled rate, and the mean of
    // the runs' rates with a t interval over runs (samples within a run are not
    // independent; runs are).
    d["false_alarm_rate"] = {{"pooled", monitored ? nlohmann::json(static_cast<double>(alarms) /
                                                                   static_cast<double>(monitored))
                                                  : nlohmann::json()},
                             {"per_run", interval_json(mean_interval(rates, kConfidence))},
                             {"alpha", alpha}};
    if (attacked) {
      d["p_detect"] = share_json(detected, rows.size());
      d["detection_delay_s"] = {{"n", delays.size()},
                                {"p10", number_or_null(quantile(delays, 0.1))},
                                {"p50", number_or_null(quantile(delays, 0.5))},
                                {"p90", number_or_null(quantile(delays, 0.9))},
                                {"mean", interval_json(mean_interval(delays, kConfidence))}};
    }
    d["threshold_disagreements"] = disagreements;
    d["statistics_excluded"] = excluded;  // samples without a statistic (not in the ROC)
    if (disagreements == 0) {
      if (const auto roc = roc_curve(null, window)) d["roc"] = to_json(*roc);
    }
    dets.push_back(std::move(d));
  }
  c["detectors"] = dets;
  return c;
}

// Files of a campaign are written whole or not at all: a temporary beside, then rename.
void write_file_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  const auto fail = [&](const char* what) {
    throw std::runtime_error(fmt::format("{} {}: {}", what, tmp.string(), std::strerror(errno)));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) fail("cannot create");
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      errno = e;
      fail("write");
    }
    done += static_cast<std::size_t>(n);
  }
  // On disk before it replaces the old file, and the rename on disk before we go on.
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    fail("fsync");
  }
  ::close(fd);
  fs::rename(tmp, path);
  const fs::path parent = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  const int dir = ::open(parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

std::string csv_field(const nlohmann::json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) {
    std::string s = v.get<std::string>();
    if (s.find_first_of(",\"") == std::string::npos) return s;
    std::string q = "\"";
    for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
  }
  return v.dump();
}

std::string cells_csv(const SweepPlan& plan, const nlohmann::json& cells) {
  std::vector<std::string> header = {"cell"};
  for (const auto& a : plan.axes) header.push_back(a.key);
  for (const char* h : {"runs", "expectations_held", "held_lo", "held_hi", "stable", "cost_mean",
                        "cost_ci95", "cost_n"})
    header.emplace_back(h);
  std::vector<std::string> detector_names;
  for (const auto& c : cells)
    if (c.contains("detectors"))
      for (const auto& d : c["detectors"]) {
        const auto name = d["name"].get<std::string>();
        if (std::find(detector_names.begin(), detector_names.end(), name) == detector_names.end())
          detector_names.push_back(name);
      }
  for (const auto& n : detector_names)
    for (const char* h : {"p_detect", "p_detect_lo", "p_detect_hi", "delay_p50_s",
                          "false_alarm_rate", "false_alarm_ci95", "auc", "pd_at_threshold"})
      header.push_back(n + "." + h);
  std::string out = fmt::format("{}\n", fmt::join(header, ","));
  for (const auto& c : cells) {
    std::vector<std::string> row = {std::to_string(c["cell"].get<std::uint64_t>())};
    for (const auto& a : plan.axes) row.push_back(csv_field(c["set"][a.key]));
    row.push_back(std::to_string(c["runs"].get<std::uint64_t>()));
    row.push_back(csv_field(c["expectations_held"]["share"]));
    row.push_back(csv_field(c["expectations_held"]["wilson95"][0]));
    row.push_back(csv_field(c["expectations_held"]["wilson95"][1]));
    row.push_back(csv_field(c["stable"]["share"]));
    row.push_back(csv_field(c["cost"]["mean"]));
    row.push_back(csv_field(c["cost"]["ci95"]));
    row.push_back(csv_field(c["cost"]["n"]));  // runs with a finite cost (not the unstable)
    for (const auto& n : detector_names) {
      const nlohmann::json* d = nullptr;
      if (c.contains("detectors"))
        for (const auto& x : c["detectors"])
          if (x["name"] == n) d = &x;
      const auto get = [&](std::initializer_list<const char*> path) -> std::string {
        if (d == nullptr) return "";
        const nlohmann::json* v = d;
        for (const char* k : path) {
          if (!v->is_object() || !v->contains(k)) return "";
          v = &(*v)[k];
        }
        return csv_field(*v);
      };
      row.push_back(get({"p_detect", "share"}));
      row.push_back(d && d->contains("p_detect") ? csv_field((*d)["p_detect"]["wilson95"][0]) : "");
      row.push_back(d && d->contains("p_detect") ? csv_field((*d)["p_detect"]["wilson95"][1]) : "");
      row.push_back(get({"detection_delay_s", "p50"}));
      row.push_back(get({"false_alarm_rate", "per_run", "mean"}));
      row.push_back(get({"false_alarm_rate", "per_run", "ci95"}));
      row.push_back(get({"roc", "auc"}));
      row.push_back(get({"roc", "operating_point", "p_detection"}));
    }
    out += fmt::format("{}\n", fmt::join(row, ","));
  }
  return out;
}

// The rows of runs.jsonl that belong to the plan (and shard), each validated; a partial
// last line (an interrupted write) is cut off the file and not counted.
std::map<std::uint64_t, RunRow> read_rows(const fs::path& path, const SweepPlan& plan,
                                          const SweepShard& shard, bool truncate_partial,
                                          std::ostream& err) {
  std::map<std::uint64_t, RunRow> rows;
  std::error_code ec;
  const auto st = fs::symlink_status(path, ec);
  if (!fs::exists(st)) return rows;
  if (!fs::is_regular_file(st)) throw SweepRefusal(path.string() + ": not a regular file");
  if (fs::file_size(path) / kMaxRowBytes > plan.runs())
    throw SweepRefusal(path.string() + ": larger than its campaign's rows can be");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw SweepRefusal(fmt::format("cannot read {}", path.string()));
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::size_t begin = 0, line_no = 0;
  while (begin < text.size()) {
    const std::size_t nl = text.find('\n', begin);
    ++line_no;
    const std::string where = fmt::format("{}:{}", path.string(), line_no);
    if (nl == std::string::npos) {
      if (!truncate_partial)
        throw SweepRefusal(where + ": an incomplete last line (an interrupted write?)");
      fmt::print(err, "ncs sweep: {}: dropped an incomplete last line (an interrupted write)\n",
                 where);
      fs::resize_file(path, begin);
      break;
    }
    const std::string_view line(text.data() + begin, nl - begin);
    begin = nl + 1;
    if (line.size() > kMaxRowBytes) throw SweepRefusal(where + ": line longer than 1 MiB");
    RunRow row;
    try {
      const nlohmann::json j = parse_row_text(line);
      row = parse_row(j, where);
      row.line = j.dump();  // rewritten as a fresh row would be
    } catch (const nlohmann::json::exception& e) {
      throw SweepRefusal(fmt::format("{}: not JSON: {}", where, e.what()));
    } catch (const std::invalid_argument& e) {
      throw SweepRefusal(e.what());
    }
    if (row.run >= plan.runs() || row.cell != row.run / plan.seeds ||
        row.seed != plan.first_seed + row.run % plan.seeds)
      throw SweepRefusal(
          fmt::format("{}: run {} (cell {}, seed {}) is not a run of this campaign's plan", where,
                      row.run, row.cell, row.seed));
    if (!shard.contains(row.run))
      throw SweepRefusal(fmt::format("{}: run {} is not in shard {}/{}", where, row.run,
                                     shard.index, shard.count));
    const std::uint64_t run = row.run;
    if (!rows.emplace(run, std::move(row)).second)
      throw SweepRefusal(fmt::format("{}: run {} appears twice", where, run));
  }
  return rows;
}

// A row is what a run of its cell's scenario can score: its attack, its detectors in order,
// its states, and no count above the run's samples (so no sum over rows can wrap).
void check_row_against(const RunRow& r, const Scenario& s) {
  const auto refuse = [&](const std::string& what) {
    throw SweepRefusal(
        fmt::format("run {}: {} (not a run of cell {}'s scenario)", r.run, what, r.cell));
  };
  if (r.attacked != s.attack.has_value()) refuse("'attacked' is wrong");
  if (r.detectors.size() != s.monitor.detectors.size()) refuse("its detectors differ");
  const auto n = static_cast<std::size_t>(s.model->n());
  if (!r.max_state_deviation.empty() && r.max_state_deviation.size() != n)
    refuse("'max_state_deviation' has the wrong size");
  const std::uint64_t samples = s.samples();
  for (std::size_t i = 0; i < r.detectors.size(); ++i) {
    const auto& d = r.detectors[i];
    if (d.name != s.monitor.detectors[i]) refuse("detector " + d.name + " is not the scenario's");
    const std::uint64_t nominal = r.attacked ? d.pre_attack_monitored : d.monitored;
    if (d.monitored > samples || d.window_monitored > samples - d.monitored ||
        d.pre_attack_monitored > d.monitored || d.threshold_disagreements > samples ||
        d.statistics_excluded > samples || d.null_statistics.total() > nominal ||
        d.window_statistics.total() > d.window_monitored)
      refuse("detector " + d.name + ": counts above the run's samples");
  }
}

// Every cell's scenario, in cell order; a bad value throws ScenarioError naming its --set.
std::vector<Scenario> load_cells(const SweepPlan& plan) {
  std::vector<Scenario> scenarios;
  for (std::uint64_t c = 0; c < plan.cells(); ++c)
    scenarios.push_back(
        load_scenario_string(plan.scenario_text, plan.scenario_source, plan.cell_overrides(c)));
  return scenarios;
}

nlohmann::json aggregate(const SweepPlan& plan, const std::vector<Scenario>& scenarios,
                         const std::map<std::uint64_t, RunRow>& rows) {
  std::vector<std::vector<const RunRow*>> by_cell(static_cast<std::size_t>(plan.cells()));
  for (const auto& [run, row] : rows) by_cell[static_cast<std::size_t>(row.cell)].push_back(&row);
  nlohmann::json cells = nlohmann::json::array();
  for (std::uint64_t c = 0; c < plan.cells(); ++c) {
    const Scenario& s = scenarios[static_cast<std::size_t>(c)];
    const auto& rs = by_cell[static_cast<std::size_t>(c)];
    for (const auto* r : rs) check_row_against(*r, s);
    cells.push_back(aggregate_cell(plan, c, rs, s.monitor.alpha));
  }
  return cells;
}

// Writes cells.json and cells.csv; returns the cells.
nlohmann::json write_aggregates(const fs::path& dir, const SweepPlan& plan,
                                const std::vector<Scenario>& scenarios,
                                const std::map<std::uint64_t, RunRow>& rows) {
  nlohmann::json cells = aggregate(plan, scenarios, rows);
  nlohmann::json doc = {{"plan", plan.to_json()},    {"runs", rows.size()},
                        {"confidence", kConfidence}, {"version", kVersion},
                        {"git_commit", kGitCommit},  {"cells", cells}};
  write_file_atomically(dir / kCellsFile, doc.dump(1) + "\n");
  write_file_atomically(dir / kCellsCsv, cells_csv(plan, cells));
  return cells;
}

void print_cells(std::ostream& out, const nlohmann::json& cells) {
  for (const auto& c : cells) {
    std::vector<std::string> set;
    for (const auto& [k, v] : c["set"].items()) set.push_back(k + "=" + v.get<std::string>());
    fmt::print(out, "cell {}{}: {} runs", c["cell"].get<std::uint64_t>(),
               set.empty() ? "" : " (" + fmt::format("{}", fmt::join(set, ", ")) + ")",
               c["runs"].get<std::uint64_t>());
    if (!c.contains("detectors")) {
      fmt::print(out, "\n");
      continue;
    }
    fmt::print(out, ", expectations held {}\n", c["expectations_held"]["count"].dump());
    for (const auto& d : c["detectors"]) {
      fmt::print(out, "  {:11}", d["name"].get<std::string>());
      if (d.contains("p_detect")) {
        const auto& p = d["p_detect"];
        fmt::print(out, " P(detect) {}/{} [{:.3f}, {:.3f}], delay p50 {}", p["count"].dump(),
                   p["of"].dump(), p["wilson95"][0].get<double>(), p["wilson95"][1].get<double>(),
                   d["detection_delay_s"]["p50"].is_null()
                       ? std::string("—")
                       : fmt::format("{:.3g} s", d["detection_delay_s"]["p50"].get<double>()));
      }
      const auto& fa = d["false_alarm_rate"]["per_run"];
      if (!fa["mean"].is_null())
        fmt::print(out, " false alarms {:.4g}{} (alpha {:g})", fa["mean"].get<double>(),
                   fa["ci95"].is_null() ? "" : fmt::format(" ± {:.2g}", fa["ci95"].get<double>()),
                   d["false_alarm_rate"]["alpha"].get<double>());
      if (d.contains("roc")) fmt::print(out, " AUC {:.3f}", d["roc"]["auc"].get<double>());
      fmt::print(out, "\n");
    }
  }
}

// One writer per campaign directory: flock on its .lock file, held for the command.
class DirectoryLock {
 public:
  explicit DirectoryLock(const fs::path& dir) {
    const std::string path = (dir / ".lock").string();
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd_ < 0)
      throw std::runtime_error(fmt::format("cannot open {}: {}", path, std::strerror(errno)));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      ::close(fd_);
      if (e == EWOULDBLOCK)
        throw SweepRefusal(
            fmt::format("{}: another ncs sweep is writing this campaign", dir.string()));
      throw std::runtime_error(fmt::format("flock {}: {}", path, std::strerror(e)));
    }
  }
  ~DirectoryLock() { ::close(fd_); }
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};

// The campaign directory: created when missing; a symbolic link or a file is refused.
void prepare_directory(const fs::path& dir) {
  std::error_code ec;
  const auto st = fs::symlink_status(dir, ec);
  if (fs::is_symlink(st)) throw SweepRefusal(dir.string() + ": a symbolic link, not a directory");
  if (fs::exists(st) && !fs::is_directory(st))
    throw SweepRefusal(dir.string() + ": exists and is not a directory");
  fs::create_directories(dir);
}

struct PlanFile {
  SweepPlan plan;
  SweepShard shard;
};

std::optional<PlanFile> read_plan_file(const fs::path& dir) {
  const fs::path path = dir / kPlanFile;
  std::error_code ec;
  const auto st = fs::symlink_status(path, ec);
  if (!fs::exists(st)) return std::nullopt;
  if (!fs::is_regular_file(st)) throw SweepRefusal(path.string() + ": not a regular file");
  if (fs::file_size(path) > (8u << 20)) throw SweepRefusal(path.string() + ": larger than 8 MiB");
  std::ifstream f(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  try {
    const auto j = nlohmann::json::parse(text);
    PlanFile p{SweepPlan::from_json(field<nlohmann::json>(j, "plan", path.string())), {}};
    const auto shard = field<nlohmann::json>(j, "shard", path.string());
    p.shard.index = field<std::uint64_t>(shard, "index", path.string() + ": shard");
    p.shard.count = field<std::uint64_t>(shard, "count", path.string() + ": shard");
    if (p.shard.count == 0 || p.shard.index == 0 || p.shard.index > p.shard.count ||
        p.shard.count > p.plan.runs())
      throw std::invalid_argument("shard index and count out of range");
    return p;
  } catch (const nlohmann::json::exception& e) {
    throw SweepRefusal(fmt::format("{}: not JSON: {}", path.string(), e.what()));
  } catch (const std::invalid_argument& e) {
    throw SweepRefusal(fmt::format("{}: {}", path.string(), e.what()));
  }
}

void write_plan_file(const fs::path& dir, const SweepPlan& plan, const SweepShard& shard) {
  const nlohmann::json j = {{"plan", plan.to_json()},
                            {"shard", {{"index", shard.index}, {"count", shard.count}}},
                            {"version", kVersion},
                            {"git_commit", kGitCommit}};
  write_file_atomically(dir / kPlanFile, j.dump(1) + "\n");
}

std::string duration_text(double s) {
  if (!std::isfinite(s)) return "?";
  if (s < 90) return fmt::format("{:.0f} s", s);
  if (s < 5400) return fmt::format("{:.0f} min", s / 60);
  return fmt::format("{:.1f} h", s / 3600);
}

// Appends rows to runs.jsonl: each a whole line in one write(2), so a SIGKILL leaves at
// most one partial line, which the next run cuts off.
class RowAppender {
 public:
  explicit RowAppender(const fs::path& path) : path_(path.string()) {
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd_ < 0)
      throw std::runtime_error(fmt::format("cannot open {}: {}", path_, std::strerror(errno)));
  }
  ~RowAppender() { ::close(fd_); }
  RowAppender(const RowAppender&) = delete;
  RowAppender& operator=(const RowAppender&) =
      delete;  /// A failed write is cut off again (the file ends with a whole row) and ends
               /// appending.
  void append(const std::string& line) {
    if (failed_) throw std::runtime_error(fmt::format("{}: an earlier write failed", path_));
    const off_t start = ::lseek(fd_, 0, SEEK_END);
    std::size_t done = 0;
    while (done < line.size()) {
      const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        const int e = errno;
        failed_ = true;
        if (start >= 0 && ::ftruncate(fd_, start) != 0) {
          // The next run cuts a partial last line off anyway.
        }
        throw std::runtime_error(fmt::format("write {}: {}", path_, std::strerror(e)));
      }
      done += static_cast<std::size_t>(n);
    }
  }
  void sync() {
    if (::fsync(fd_) != 0)
      throw std::runtime_error(fmt::format("fsync {}: {}", path_, std::strerror(errno)));
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool failed_ = false;
};

std::string plan_difference(const SweepPlan& a, const SweepPlan& b) {
  if (a.scenario_text != b.scenario_text) return "the scenario's text";
  if (a.axes.size() != b.axes.size()) return "the --set keys";
  for (std::size_t i = 0; i < a.axes.size(); ++i) {
    if (a.axes[i].key != b.axes[i].key) return "the --set keys";
    if (a.axes[i].values.size() != b.axes[i].values.size()) return "the values of " + a.axes[i].key;
    for (std::size_t v = 0; v < a.axes[i].values.size(); ++v)
      if (a.axes[i].values[v].value != b.axes[i].values[v].value)
        return "the values of " + a.axes[i].key;
  }
  if (a.first_seed != b.first_seed || a.seeds != b.seeds) return "the seeds";
  return "";
}

}  // namespace

std::uint64_t SweepPlan::cells() const {
  std::uint64_t n = 1;
  for (const auto& a : axes) n *= a.values.size();
  return n;
}

std::vector<ScenarioOverride> SweepPlan::cell_overrides(std::uint64_t cell) const {
  std::vector<ScenarioOverride> out(axes.size());
  for (std::size_t i = axes.size(); i-- > 0;) {
    const std::uint64_t n = axes[i].values.size();
    out[i] = axes[i].values[static_cast<std::size_t>(cell % n)];
    cell /= n;
  }
  return out;
}

nlohmann::json SweepPlan::to_json() const {
  nlohmann::json axes_json = nlohmann::json::array();
  for (const auto& a : axes) {
    nlohmann::json values = nlohmann::json::array();
    for (const auto& v : a.values) values.push_back(v.value);
    axes_json.push_back({{"key", a.key}, {"values", values}});
  }
  return {{"scenario_source", scenario_source},
          {"scenario_text", scenario_text},
          {"axes", axes_json},
          {"first_seed", first_seed},
          {"seeds", seeds}};
}

SweepPlan SweepPlan::from_json(const nlohmann::json& j) {
  SweepPlan p;
  p.scenario_source = field<std::string>(j, "scenario_source", "plan");
  p.scenario_text = field<std::string>(j, "scenario_text", "plan");
  p.first_seed = field<std::uint64_t>(j, "first_seed", "plan");
  p.seeds = field<std::uint64_t>(j, "seeds", "plan");
  if (p.seeds == 0) throw std::invalid_argument("plan: seeds must be at least 1");
  const auto axes = field<nlohmann::json>(j, "axes", "plan");
  if (!axes.is_array()) throw std::invalid_argument("plan: 'axes' is not an array");
  for (const auto& a : axes) {
    SweepAxis axis;
    axis.key = field<std::string>(a, "key", "plan: axis");
    const auto values = field<std::vector<std::string>>(a, "values", "plan: axis " + axis.key);
    if (values.empty()) throw std::invalid_argument("plan: axis " + axis.key + " has no values");
    for (const auto& v : values) {
      try {
        axis.values.push_back(parse_override(axis.key + "=" + v));
      } catch (const ScenarioError& e) {
        throw std::invalid_argument(std::string("plan: ") + e.what());
      }
    }
    for (const auto& other : p.axes)
      if (other.key == axis.key) throw std::invalid_argument("plan: axis " + axis.key + " twice");
    p.axes.push_back(std::move(axis));
  }
  std::uint64_t cells = 1, runs = 0;
  for (const auto& a : p.axes)
    if (__builtin_mul_overflow(cells, a.values.size(), &cells)) cells = ~0ull;
  if (cells > kMaxCells || __builtin_mul_overflow(cells, p.seeds, &runs))
    throw std::invalid_argument("plan: too many cells or runs");
  return p;
}

bool SweepPlan::operator==(const SweepPlan& o) const { return plan_difference(*this, o).empty(); }

SweepShard SweepShard::parse(const std::string& text) {
  const auto slash = text.find('/');
  SweepShard s;
  try {
    if (slash == std::string::npos || text.find_first_not_of("0123456789/") != std::string::npos)
      throw std::invalid_argument("");
    std::size_t used = 0;
    s.index = std::stoull(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("");
    s.count = std::stoull(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument(fmt::format("--shard wants K/N (e.g. 2/8), got '{}'", text));
  }
  if (s.count == 0 || s.index == 0 || s.index > s.count)
    throw std::invalid_argument(fmt::format("--shard {}: needs 1 <= K <= N", text));
  return s;
}

namespace {

// Joins the shards into cmd.out_dir and returns its cells; throws SweepRefusal on input
// refused.
nlohmann::json merge_into(const SweepMergeCommand& cmd, std::ostream& out, std::ostream& err) {
  if (cmd.shard_dirs.empty()) throw SweepRefusal("merge needs the shards' directories");
  if (cmd.out_dir.empty()) throw SweepRefusal("merge needs --out");
  std::optional<SweepPlan> plan;
  std::map<std::uint64_t, RunRow> rows;
  std::uint64_t count = 0;
  std::vector<bool> have_shard;
  for (const auto& d : cmd.shard_dirs) {
    const auto p = read_plan_file(d);
    if (!p) throw SweepRefusal(fmt::format("{}: no {} (not a campaign directory)", d, kPlanFile));
    if (!plan) {
      plan = p->plan;
      count = p->shard.count;
      have_shard.assign(static_cast<std::size_t>(count), false);
    } else if (const auto diff = plan_difference(*plan, p->plan); !diff.empty()) {
      throw SweepRefusal(fmt::format("{}: another campaign (it differs in {})", d, diff));
    } else if (p->shard.count != count) {
      throw SweepRefusal(
          fmt::format("{}: shard of {}, the others of {}", d, p->shard.count, count));
    }
    if (have_shard[static_cast<std::size_t>(p->shard.index - 1)])
      throw SweepRefusal(fmt::format("{}: shard {}/{} given twice", d, p->shard.index, count));
    have_shard[static_cast<std::size_t>(p->shard.index - 1)] = true;
    auto shard_rows = read_rows(fs::path(d) / kRunsFile, *plan, p->shard, false, err);
    rows.merge(shard_rows);
  }
  std::vector<std::uint64_t> missing_shards;
  for (std::size_t i = 0; i < have_shard.size(); ++i)
    if (!have_shard[i]) missing_shards.push_back(i + 1);
  if (!missing_shards.empty())
    throw SweepRefusal(
        fmt::format("shards {} of {} are missing", fmt::join(missing_shards, ", "), count));
  if (rows.size() != plan->runs())
    throw SweepRefusal(
        fmt::format("the shards hold {} of the campaign's {} runs (finish them: "
                    "rerun `ncs sweep --shard K/N` on the short ones)",
                    rows.size(), plan->runs()));
  const fs::path dir(cmd.out_dir);
  prepare_directory(dir);
  DirectoryLock lock(dir);
  if (fs::exists(dir / kPlanFile)) throw SweepRefusal(dir.string() + ": already holds a campaign");
  if (!cmd.source_name.empty()) plan->scenario_source = cmd.source_name;
  // Aggregates first (they may refuse a row); the plan last: a directory without it is
  // no campaign yet, so a failed merge can be repeated.
  std::string text;
  for (const auto& [run, row] : rows) text += row.line + "\n";
  write_file_atomically(dir / kRunsFile, text);
  const nlohmann::json cells = write_aggregates(dir, *plan, load_cells(*plan), rows);
  write_plan_file(dir, *plan, SweepShard{});
  fmt::print(out, "ncs sweep merge: {} runs of {} shards in {}/\n", rows.size(), count,
             dir.string());
  return cells;
}

// A word for sh: single-quoted, each ' written as '\''.
std::string shell_quote(const std::string& word) {
  std::string q = "'";
  for (const char ch : word) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

// The campaign as a Slurm array job: task K runs shard K/T into shards/K; sbatch --wait
// returns when every task has ended, then the shards merge into `dir`. A rerun resubmits
// and each task resumes its shard.
int run_sweep_on_slurm(const SweepCommand& cmd, const SweepPlan& plan, const fs::path& dir,
                       std::ostream& out, std::ostream& err) {
  const std::uint64_t tasks = cmd.slurm_tasks > 0
                                  ? cmd.slurm_tasks
                                  : std::min<std::uint64_t>(plan.runs(), kDefaultSlurmTasks);
  if (tasks > plan.runs())
    throw SweepRefusal(
        fmt::format("--slurm-tasks {} is more than the campaign's {} runs", tasks, plan.runs()));
  prepare_directory(dir);
  if (fs::exists(dir / kPlanFile))
    throw SweepRefusal(dir.string() + ": already holds a merged campaign");
  const fs::path shards = fs::absolute(dir / "shards");
  // Paths go into a shell script and an sbatch filename pattern.
  if (shards.string().find_first_of("\n\r\t\"'$`\\%") != std::string::npos)
    throw SweepRefusal(fmt::format(
        "--slurm: {} holds a character the job script would have to escape (quote, $, `, \\, "
        "%, or a control character); choose another --out",
        shards.string()));
  prepare_directory(shards);
  // The tasks read this copy: the campaign is the text it was started with.
  const fs::path scenario = shards / "scenario.toml";
  if (!fs::exists(scenario)) {
    write_file_atomically(scenario, plan.scenario_text);
  } else {
    std::ifstream f(scenario, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (text != plan.scenario_text)
      throw SweepRefusal(scenario.string() + " holds another scenario; choose another --out");
  }
  std::vector<std::string> words = {(fs::path(executable_directory()) / "ncs").string(),
                                    "sweep",
                                    scenario.string(),
                                    "--seeds",
                                    std::to_string(plan.seeds),
                                    "--first-seed",
                                    std::to_string(plan.first_seed)};
  for (const auto& text : cmd.set) {
    words.emplace_back("--set");
    words.push_back(text);
  }
  std::string command;
  for (const auto& w : words) command += shell_quote(w) + " ";
  const std::string script = fmt::format(
      "#!/bin/sh\n"
      "# ncs sweep --slurm: task K of {0} runs shard K/{0} of the campaign.\n"
      "#SBATCH --array=1-{0}\n"
      "#SBATCH --job-name=ncs-sweep\n"
      "exec {2}--shard \"$SLURM_ARRAY_TASK_ID/{0}\" --out {1}/\"$SLURM_ARRAY_TASK_ID\" "
      "--quiet --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
      tasks, shell_quote(shards.string()), command);
  write_file_atomically(shards / "job.sh", script);
  // Without a configuration file sbatch falls back to DNS SRV lookups for a controller
  // ("configless" Slurm); a campaign names its cluster explicitly instead.
  const char* conf = std::getenv("SLURM_CONF");
  if ((conf == nullptr || !fs::is_regular_file(conf)) &&
      !fs::is_regular_file("/etc/slurm/slurm.conf"))
    throw SweepRefusal(
        "--slurm: no Slurm configuration (SLURM_CONF or /etc/slurm/slurm.conf); on a cluster "
        "run it where sbatch works");
  std::vector<std::string> argv = {"sbatch", "--wait",
                                   "--output=" + (shards / "slurm-%A_%a.out").string()};
  argv.insert(argv.end(), cmd.sbatch_args.begin(), cmd.sbatch_args.end());
  argv.push_back((shards / "job.sh").string());
  fmt::print(err, "ncs sweep: submitting {} tasks: {}\n", tasks, fmt::join(argv, " "));
  transport::ExitStatus status;
  try {
    transport::ChildOptions opt;
    opt.argv = argv;
    opt.search_path = true;
    transport::ChildProcess sbatch(opt);
    status = sbatch.wait();
  } catch (const transport::SpawnError& e) {
    throw std::runtime_error(fmt::format("cannot run sbatch: {} (is Slurm installed?)", e.what()));
  }
  if (!status.success())
    throw std::runtime_error(fmt::format(
        "sbatch --wait ended with {}: some task failed (logs: {}/slurm-*.out); rerun the same "
        "command to resume",
        status.describe(), shards.string()));
  SweepMergeCommand merge;
  for (std::uint64_t k = 1; k <= tasks; ++k)
    merge.shard_dirs.push_back((shards / std::to_string(k)).string());
  merge.out_dir = dir.string();
  merge.source_name = plan.scenario_source;
  const nlohmann::json cells = merge_into(merge, out, err);
  if (!cmd.quiet) print_cells(out, cells);
  return kExitOk;
}

}  // namespace

int run_sweep(const SweepCommand& cmd, std::ostream& out, std::ostream& err) {
  SweepPlan plan;
  SweepShard shard;
  std::vector<Scenario> scenarios;
  try {
    if (cmd.seeds == 0) throw std::invalid_argument("--seeds N (at least 1) is required");
    if (cmd.shard) shard = SweepShard::parse(*cmd.shard);
    plan.scenario_source = cmd.scenario.empty() ? kDefaultScenarioSource : cmd.scenario;
    plan.scenario_text =
        cmd.scenario.empty() ? default_scenario_text() : read_scenario_text(cmd.scenario);
    plan.first_seed = cmd.first_seed;
    plan.seeds = cmd.seeds;
    for (const auto& text : cmd.set) {
      SweepAxis axis;
      axis.values = parse_override_list(text);
      axis.key = axis.values.front().key;
      for (const auto& a : plan.axes)
        if (a.key == axis.key)
          throw std::invalid_argument(fmt::format("--set {}: the key is set twice", axis.key));
      plan.axes.push_back(std::move(axis));
    }
    std::uint64_t cells = 1, runs = 0;
    for (const auto& a : plan.axes)
      if (__builtin_mul_overflow(cells, a.values.size(), &cells)) cells = ~0ull;
    if (__builtin_mul_overflow(cells, plan.seeds, &runs) || cells > kMaxCells)
      throw std::invalid_argument(fmt::format(
          "the grid has {} cells of {} seeds: more than a campaign holds (at most {} cells)", cells,
          plan.seeds, kMaxCells));  // Every cell's scenario loads before anything runs: a bad value
                                    // refuses the campaign.
    scenarios = load_cells(plan);
  } catch (const ScenarioError& e) {
    fmt::print(err, "ncs sweep: {}\n", e.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    fmt::print(err, "ncs sweep: {}\n", e.what());
    return kExitBadInput;
  }
  const fs::path dir =
      cmd.out_dir.empty() ? fs::path("sweeps") / scenarios.front().name : fs::path(cmd.out_dir);
  try {
    if (cmd.slurm) {
      if (cmd.shard) throw SweepRefusal("--slurm makes its own shards; drop --shard");
      return run_sweep_on_slurm(cmd, plan, dir, out, err);
    }
    prepare_directory(dir);
    DirectoryLock lock(dir);
    if (const auto existing = read_plan_file(dir)) {
      const std::string diff = plan_difference(existing->plan, plan);
      if (!diff.empty())
        throw SweepRefusal(
            fmt::format("{} holds another campaign (it differs in {}); choose another --out",
                        dir.string(), diff));
      if (existing->shard.index != shard.index || existing->shard.count != shard.count)
        throw SweepRefusal(fmt::format("{} holds shard {}/{} of this campaign, not {}/{}",
                                       dir.string(), existing->shard.index, existing->shard.count,
                                       shard.index, shard.count));
    }
    const bool new_campaign = !fs::exists(dir / kPlanFile);
    auto rows = read_rows(dir / kRunsFile, plan, shard, true, err);
    std::vector<std::uint64_t> pending;
    std::uint64_t in_shard = 0;
    for (std::uint64_t i = 0; i < plan.runs(); ++i) {
      if (!shard.contains(i)) continue;
      ++in_shard;
      if (!rows.count(i)) pending.push_back(i);
    }
    if (!rows.empty() && !pending.empty())
      fmt::print(err, "ncs sweep: resuming: {} of {} runs already in {}\n", rows.size(), in_shard,
                 (dir / kRunsFile).string());

    // The designs of the cells still to run, once each.
    std::vector<std::optional<SystemDesign>> designs(scenarios.size());
    std::vector<char> needed(scenarios.size(), 0);
    for (const auto i : pending) needed[static_cast<std::size_t>(i / plan.seeds)] = 1;
    std::vector<std::size_t> cells_needed;
    for (std::size_t c = 0; c < needed.size(); ++c)
      if (needed[c]) cells_needed.push_back(c);
    parallel_for(cells_needed.size(), std::max(1u, cmd.jobs), [&](std::size_t i) {
      designs[cells_needed[i]] = design_system(scenarios[cells_needed[i]]);
    });
    // The directory is bound to the plan only once every cell's design stood.
    if (new_campaign) write_plan_file(dir, plan, shard);
    RowAppender appender(dir / kRunsFile);
    std::mutex mutex;
    std::uint64_t done = 0;
    const auto start = std::chrono::steady_clock::now();
    auto last_shown = start - kProgressInterval;
    ProgressLine progress(err, &err == &std::cerr && ::isatty(STDERR_FILENO) == 1);
    std::map<std::uint64_t, RunRow> fresh;
    std::atomic<bool> stopped{false};
    parallel_for(pending.size(), std::max(1u, cmd.jobs), [&](std::size_t p) {
      if (stopped) return;  // after a failed write: the campaign resumes from the file
      const std::uint64_t run = pending[p];
      const auto cell = static_cast<std::size_t>(run / plan.seeds);
      SimulationOptions opt;
      opt.seed = plan.first_seed + run % plan.seeds;
      opt.summaries = false;
      const auto result = simulate(scenarios[cell], *designs[cell], opt);
      const nlohmann::json j = row_json(run, cell, opt.seed, result.score);
      RunRow row = parse_row(j, "run " + std::to_string(run));
      row.line = j.dump();
      const std::string line = row.line + "\n";
      std::lock_guard guard(mutex);
      try {
        appender.append(line);
      } catch (...) {
        stopped = true;
        throw;
      }
      fresh.emplace(run, std::move(row));
      ++done;
      const auto now = std::chrono::steady_clock::now();
      if (!cmd.quiet && (now - last_shown >= kProgressInterval || done == pending.size())) {
        last_shown = now;
        const double elapsed = std::chrono::duration<double>(now - start).count();
        const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
        progress.show(
            fmt::format("ncs sweep: {}/{} runs, {:.3g} runs/s, ETA {}", done, pending.size(), rate,
                        duration_text(rate > 0 ? static_cast<double>(pending.size() - done) / rate
                                               : std::nan(""))),
            done == pending.size());
      }
    });
    appender.sync();
    rows.merge(fresh);
    // In run order, so that equal plans give equal files whatever the threads did.
    std::string sorted;
    for (const auto& [run, row] : rows) sorted += row.line + "\n";
    write_file_atomically(dir / kRunsFile, sorted);
    if (shard.count > 1) {
      fmt::print(out,
                 "ncs sweep: shard {}/{}: {} runs in {}; join the shards with `ncs sweep merge`\n",
                 shard.index, shard.count, rows.size(), (dir / kRunsFile).string());
      return kExitOk;
    }
    const nlohmann::json cells = write_aggregates(dir, plan, scenarios, rows);
    if (!cmd.quiet) print_cells(out, cells);
    fmt::print(out, "ncs sweep: {} runs of {} cells in {}/ (runs.jsonl, cells.json, cells.csv)\n",
               rows.size(), plan.cells(), dir.string());
    return kExitOk;
  } catch (const SweepRefusal& e) {
    fmt::print(err, "ncs sweep: {}\n", e.what());
    return kExitBadInput;
  } catch (const DesignError& e) {
    fmt::print(err, "ncs sweep: design refused: {}\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    fmt::print(err, "ncs sweep: {}\n", e.what());
    return kExitRuntimeError;
  }
}

int run_sweep_merge(const SweepMergeCommand& cmd, std::ostream& out, std::ostream& err) {
  try {
    merge_into(cmd, out, err);
    return kExitOk;
  } catch (const SweepRefusal& e) {
    fmt::print(err, "ncs sweep merge: {}\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    fmt::print(err, "ncs sweep merge: {}\n", e.what());
    return kExitRuntimeError;
  }
}

}  // namespace ncs
