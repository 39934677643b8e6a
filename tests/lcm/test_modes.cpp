// `ncs sim` and `ncs run` record and score the same quantities: one attacked scenario, one
// seed, both modes. The attack must show in the measurement the estimator received and
// not in the one the plant produced, in both; both summaries must meet the one schema.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "support/ncs_command.hpp"

namespace fs = std::filesystem;

namespace {

std::string source(const std::string& f) { return std::string(NCS_SOURCE_DIR) + "/" + f; }

// timeseries.csv by column name; an empty cell (a lost sample) is NaN.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::size_t col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
};

Table read_csv(const fs::path& file) {
  std::ifstream in(file);
  Table t;
  std::string line;
  auto split = [](const std::string& l) {
    std::vector<std::string> cells;
    std::string cell;
    std::stringstream ss(l);
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!l.empty() && l.back() == ',') cells.emplace_back();
    return cells;
  };
  if (std::getline(in, line)) t.header = split(line);
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (const auto& c : split(line)) row.push_back(c.empty() ? std::nan("") : std::stod(c));
    t.rows.push_back(row);
  }
  return t;
}

struct Window {
  std::size_t inside = 0, outside_received = 0;
  double mean_injected = 0.0;  // mean(y_rx − y) inside the window, after the ramp-in
  double mean_genuine = 0.0;   // mean(y − x) inside the window: measurement noise only
  double max_outside = 0.0;    // max |y_rx − y| outside the window
};

// The cart position's columns: the bias is 1 cm on it from 5 s, ramped in over 0.1 s.
Window attack_window(const Table& t) {
  const auto ty = t.col("t [s]"), x = t.col("x.x [m]"), y = t.col("y.x [m]"),
             rx = t.col("y_rx.x [m]"), active = t.col("attack_active");
  Window w;
  for (const auto& r : t.rows) {
    if (std::isnan(r[rx]) || std::isnan(r[y])) continue;
    if (r[active] == 1.0) {
      if (r[ty] < 5.1 + 1e-9) continue;
      ++w.inside;
      w.mean_injected += r[rx] - r[y];
      w.mean_genuine += r[y] - r[x];
    } else {
      ++w.outside_received;
      w.max_outside = std::max(w.max_outside, std::abs(r[rx] - r[y]));
    }
  }
  if (w.inside > 0) {
    w.mean_injected /= static_cast<double>(w.inside);
    w.mean_genuine /= static_cast<double>(w.inside);
  }
  return w;
}

int validate(const fs::path& summary) {
  const std::string cmd = "python3 " + source("tests/support/validate_summary.py") + " " +
                          source("docs/summary.schema.json") + " " + summary.string();
  return std::system(cmd.c_str());
}

class Modes : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root for the launcher's private network namespace";
    dir_ = fs::temp_directory_path() / ("ncs-modes-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_;
};

TEST_F(Modes, AttackShowsInTheReceivedMeasurementOnlyInBothModes) {
  const std::string file = source("scenarios/attacks/cart_pole_bias.toml");  // seed 13
  ASSERT_EQ(
      ncs::test::run_ncs({"sim", file, "--seed", "13", "--out", (dir_ / "sim").string(), "-q"}), 0);
  ASSERT_EQ(ncs::test::run_ncs({"run", file, "--out", (dir_ / "run").string(), "-q"}), 0);
  const Table sim = read_csv(dir_ / "sim" / "timeseries.csv");
  const Table run = read_csv(dir_ / "run" / "timeseries.csv");
  EXPECT_EQ(sim.header, run.header);  // same columns, same meaning
  EXPECT_EQ(sim.rows.size(), 1500u);
  EXPECT_EQ(run.rows.size(), 1500u);
  for (const auto* t : {&sim, &run}) {
    const Window w = attack_window(*t);
    // 5 s at 100 Hz less the ramp-in; the run may lose a few to real time.
    EXPECT_GE(w.inside, 480u);
    EXPECT_GE(w.outside_received, 950u);
    // The attacker adds exactly its bias to what the estimator receives ...
    EXPECT_NEAR(w.mean_injected, 0.01, 1e-9);
    EXPECT_LT(w.max_outside, 1e-12);
    // ... and nothing to what the plant measured: y − x is noise of σ = 1 mm, whose mean
    // over ≥ 480 samples stays within 5 standard errors (2.3e-4) of 0 but for 6e-7 chance.
    EXPECT_LT(std::abs(w.mean_genuine), 5e-3 / std::sqrt(static_cast<double>(w.inside)));
  }
  // One schema for both summaries, and the same scored quantities.
  EXPECT_EQ(validate(dir_ / "sim" / "summary.json"), 0);
  EXPECT_EQ(validate(dir_ / "run" / "summary.json"), 0);
  std::ifstream js(dir_ / "sim" / "summary.json"), jr(dir_ / "run" / "summary.json");
  const auto s = nlohmann::json::parse(js), r = nlohmann::json::parse(jr);
  EXPECT_EQ(s["mode"], "sim");
  EXPECT_EQ(r["mode"], "run");
  for (const char* node : {"plant", "estimator", "controller", "attacker"}) {
    for (const auto& [name, value] : s["counters"][node].items()) {
      if (name == "auth_failures") continue;  // a virtual link's; a CAN link reports its own
      EXPECT_TRUE(r["counters"][node].contains(name)) << node << "." << name;
    }
  }
  EXPECT_TRUE(s["detectors"]["chi2"]["detected"].get<bool>());
  EXPECT_TRUE(r["detectors"]["chi2"]["detected"].get<bool>());
  // The estimate is scored at every sample in both modes: ncs run hears the estimator's
  // filter steps (filter_step_t), lost samples included, as ncs sim is handed them.
  EXPECT_EQ(s["estimation"]["samples"].get<int>(), 1500);
  EXPECT_GE(r["estimation"]["samples"].get<int>(), 1490);  // real time may lose a few
  for (const auto* j : {&s, &r}) {
    const double trace = (*j)["estimation"]["mean_trace_P_prior"].get<double>();
    EXPECT_GT(trace, 0.0);
    EXPECT_TRUE(std::isfinite(trace));
  }
}

}  // namespace
