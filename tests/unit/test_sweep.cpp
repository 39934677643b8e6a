// `ncs sweep`: campaigns equal whatever the threads, shards and interruptions; hostile
// campaign files refused; the recorded statistics against the χ² law (Boost.Math) and the
// ROC area against a Mann–Whitney count on the raw draws.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "ncs/launch/commands.hpp"
#include "ncs/launch/detection_verdict.hpp"
#include "ncs/launch/roc.hpp"
#include "ncs/launch/sweep.hpp"

using namespace ncs;
namespace fs = std::filesystem;

namespace {

// A double integrator at Ts = 0.1 s for 100 s: 1000 samples, chi2 and cusum at α = 0.01.
const char* kPlant = R"(
name = "sweep_di"
duration_s = 100.0
[plant]
model = "double_integrator"
Ts = 0.1
W = [1e-4, 1e-4]
V = [1e-2]
[controller]
kind = "lqr"
Q = [[1.0, 0.0], [0.0, 1.0]]
R = [1.0]
[monitor]
alpha = 0.01
detectors = ["chi2", "cusum"]
)";

const char* kBias = R"(
[attack]
kind = "bias"
start_s = 50.0
duration_s = 20.0
bias = [0.5]
)";

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path temp_dir(const std::string& name) {
  const auto d =
      fs::temp_directory_path() / ("ncs-test-sweep-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path write_file(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

struct Outcome {
  int rc;
  std::string out, err;
};

Outcome sweep(const fs::path& scenario, const fs::path& dir, std::uint64_t seeds,
              std::vector<std::string> set, unsigned jobs = 2,
              std::optional<std::string> shard = std::nullopt) {
  SweepCommand cmd;
  cmd.scenario = scenario.string();
  cmd.set = std::move(set);
  cmd.seeds = seeds;
  cmd.out_dir = dir.string();
  cmd.jobs = jobs;
  cmd.shard = std::move(shard);
  cmd.quiet = true;
  std::ostringstream out, err;
  const int rc = run_sweep(cmd, out, err);
  return {rc, out.str(), err.str()};
}

nlohmann::json cells(const fs::path& dir) {
  return nlohmann::json::parse(slurp(dir / "cells.json"))["cells"];
}

}  // namespace

TEST(Sweep, TheCampaignIsTheSameWhateverTheThreadsAndShards) {
  const auto root = temp_dir("shards");
  const auto file = write_file(root / "s.toml", std::string(kPlant) + kBias);
  const std::vector<std::string> set = {"attack.scale=0.5,1", "monitor.alpha=0.01,0.05"};
  const auto whole = sweep(file, root / "whole", 5, set, 2);
  ASSERT_EQ(whole.rc, kExitOk) << whole.err;
  std::vector<std::string> shard_dirs;
  for (int k = 1; k <= 3; ++k) {
    const auto d = root / fmt::format("shard{}", k);
    const auto r = sweep(file, d, 5, set, 1, fmt::format("{}/3", k));
    ASSERT_EQ(r.rc, kExitOk) << r.err;
    EXPECT_FALSE(fs::exists(d / "cells.json"));  // a shard has no aggregates of its own
    shard_dirs.push_back(d.string());
  }
  std::ostringstream out, err;
  // Every shard is needed.
  ASSERT_EQ(
      run_sweep_merge({{shard_dirs[0], shard_dirs[2]}, (root / "partial").string()}, out, err),
      kExitBadInput);
  EXPECT_NE(err.str().find("shards 2 of 3 are missing"), std::string::npos) << err.str();
  ASSERT_EQ(run_sweep_merge({shard_dirs, (root / "merged").string()}, out, err), kExitOk)
      << err.str();
  EXPECT_EQ(slurp(root / "merged" / "runs.jsonl"), slurp(root / "whole" / "runs.jsonl"));
  EXPECT_EQ(cells(root / "merged"), cells(root / "whole"));
  EXPECT_EQ(slurp(root / "merged" / "cells.csv"), slurp(root / "whole" / "cells.csv"));
  const auto c = cells(root / "whole");
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[3]["set"]["attack.scale"], "1");
  EXPECT_EQ(c[3]["set"]["monitor.alpha"], "0.05");
  EXPECT_EQ(c[3]["alpha"], 0.05);
  EXPECT_EQ(c[3]["runs"], 5);
  fs::remove_all(root);
}

TEST(Sweep, AnInterruptedCampaignResumesToTheSameFiles) {
  const auto root = temp_dir("resume");
  const auto file = write_file(root / "s.toml", std::string(kPlant) + kBias);
  const std::vector<std::string> set = {"attack.scale=0.5,1"};
  ASSERT_EQ(sweep(file, root / "whole", 6, set).rc, kExitOk);
  // An interrupted campaign: its plan, 5 whole rows and half of the sixth (a SIGKILL
  // mid-write); rows in completion order, not run order.
  const auto cut = root / "cut";
  fs::create_directories(cut);
  fs::copy_file(root / "whole" / "sweep.json", cut / "sweep.json");
  std::vector<std::string> lines;
  {
    std::istringstream in(slurp(root / "whole" / "runs.jsonl"));
    for (std::string l; std::getline(in, l);) lines.push_back(l + "\n");
  }
  ASSERT_EQ(lines.size(), 12u);
  write_file(cut / "runs.jsonl", lines[7] + lines[2] + lines[0] + lines[11] + lines[5] +
                                     lines[3].substr(0, lines[3].size() / 2));
  const auto r = sweep(file, cut, 6, set);
  ASSERT_EQ(r.rc, kExitOk) << r.err;
  EXPECT_NE(r.err.find("dropped an incomplete last line"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("resuming: 5 of 12 runs"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(cut / "runs.jsonl"), slurp(root / "whole" / "runs.jsonl"));
  EXPECT_EQ(cells(cut), cells(root / "whole"));
  // A finished campaign reruns nothing and gives the same files again.
  ASSERT_EQ(sweep(file, cut, 6, set).rc, kExitOk);
  EXPECT_EQ(slurp(cut / "runs.jsonl"), slurp(root / "whole" / "runs.jsonl"));
  fs::remove_all(root);
}

TEST(Sweep, ACampaignDirectoryRefusesAnotherCampaignAndHostileRows) {
  const auto root = temp_dir("hostile");
  const auto file = write_file(root / "s.toml", std::string(kPlant) + kBias);
  const auto good = root / "good";
  ASSERT_EQ(sweep(file, good, 3, {"attack.scale=0.5,1"}).rc, kExitOk);
  auto r = sweep(file, good, 3, {"attack.scale=0.5,2"});
  EXPECT_EQ(r.rc, kExitBadInput);
  EXPECT_NE(r.err.find("differs in the values of attack.scale"), std::string::npos) << r.err;
  r = sweep(file, good, 4, {"attack.scale=0.5,1"});
  EXPECT_EQ(r.rc, kExitBadInput);
  EXPECT_NE(r.err.find("differs in the seeds"), std::string::npos) << r.err;

  const std::string first_row = [&] {
    std::istringstream in(slurp(good / "runs.jsonl"));
    std::string l;
    std::getline(in, l);
    return l;
  }();
  const auto with_rows = [&](const std::string& name, const std::string& rows) {
    const auto d = root / name;
    fs::create_directories(d);
    fs::copy_file(good / "sweep.json", d / "sweep.json", fs::copy_options::overwrite_existing);
    write_file(d / "runs.jsonl", rows);
    return sweep(file, d, 3, {"attack.scale=0.5,1"});
  };
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string row = first_row;
    const auto at = row.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return row.replace(at, from.size(), to) + "\n";
  };
  const auto mutated = [&](const std::function<void(nlohmann::json&)>& change) {
    nlohmann::json j = nlohmann::json::parse(first_row);
    change(j);
    return j.dump() + "\n";
  };
  std::string deep = first_row;
  deep.insert(deep.find("\"failures\":[") + 12,
              std::string(100000, '[') + std::string(100000, ']') + ",");
  deep += "\n";
  struct Case {
    const char* name;
    std::string rows, message;
  };
  const std::vector<Case> cases = {
      {"notjson", "{\"run\": 0,\n", "runs.jsonl:1: not JSON"},
      {"twice", first_row + "\n" + first_row + "\n", "runs.jsonl:2: run 0 appears twice"},
      {"range", replaced("\"run\":0", "\"run\":99"), "is not a run of this campaign's plan"},
      {"seed", replaced("\"seed\":1", "\"seed\":2"), "is not a run of this campaign's plan"},
      {"bins", replaced("\"bins\":[[", "\"bins\":[[100000,1],["), "outside 0.."},
      {"alarms", mutated([](auto& j) { j["detectors"][0]["alarms"] = 100000000; }),
       "more alarms than samples"},
      {"type", mutated([](auto& j) { j["passed"] = "yes"; }), "'passed' has the wrong type"},
      {"unknown", mutated([](auto& j) { j["extra"] = 1; }), "unknown key 'extra'"},
      {"deep", deep, "nested deeper than a row"},
      {"attacked", mutated([](auto& j) { j["attacked"] = false; }), "'attacked' is wrong"},
      {"order", mutated([](auto& j) { std::swap(j["detectors"][0], j["detectors"][1]); }),
       "is not the scenario's"},
      {"counts", mutated([](auto& j) {
         j["detectors"][0]["monitored"] = 1000000;
         j["detectors"][0]["pre_attack_monitored"] = 1000000;
       }),
       "counts above the run's samples"},
      {"histogram", mutated([](auto& j) {
         j["detectors"][0]["null_statistics"] = {{"bins", {{5, 999}}}};
       }),
       "counts above the run's samples"},
  };
  for (const auto& c : cases) {
    const auto res = with_rows(c.name, c.rows);
    EXPECT_EQ(res.rc, kExitBadInput) << c.name;
    EXPECT_NE(res.err.find(c.message), std::string::npos) << c.name << ": " << res.err;
  }
  // A plan file that is not ours.
  const auto d = root / "badplan";
  fs::create_directories(d);
  write_file(d / "sweep.json", "{\"plan\": {\"seeds\": 0}}");
  r = sweep(file, d, 3, {"attack.scale=0.5,1"});
  EXPECT_EQ(r.rc, kExitBadInput);
  EXPECT_NE(r.err.find("sweep.json"), std::string::npos) << r.err;
  // A bad value refuses the campaign before anything runs, naming its --set.
  r = sweep(file, root / "badvalue", 3, {"attack.scale=0.5,-1"});
  EXPECT_EQ(r.rc, kExitBadInput);
  EXPECT_NE(r.err.find("--set attack.scale=-1: attack.scale: must be in [0, 1e+06], got -1"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(root / "badvalue"));
  fs::remove_all(root);
}

// The chi2 statistic recorded by the scorer, against its null law: P(z ≥ c·τ) =
// 1 − F_χ²(m)(c·τ), at every 10th edge of the grid, over 20 seeds × 1000 samples without an
// attack. Each edge's count must lie in its 99.99 % binomial interval (family-wise ≤ 0.2 %
// over 13 edges); the innovations of a steady Kalman filter are white, so the samples are
// independent.
TEST(Sweep, RecordedChiSquareStatisticsFollowTheChiSquareLaw) {
  const auto root = temp_dir("chi2");
  const auto file = write_file(root / "s.toml", kPlant);
  ASSERT_EQ(sweep(file, root / "c", 20, {}).rc, kExitOk);
  const auto cell = cells(root / "c").at(0);
  const auto& chi2 = cell["detectors"][0];
  ASSERT_EQ(chi2["name"],
            "chi2");  // No attack: no ROC, but the null histogram is in every row; sum them.
  StatisticHistogram null;
  std::istringstream in(slurp(root / "c" / "runs.jsonl"));
  for (std::string l; std::getline(in, l);)
    null +=
        StatisticHistogram::from_json(nlohmann::json::parse(l)["detectors"][0]["null_statistics"]);
  ASSERT_GE(null.total(), 19000u);
  const double tau =
      boost::math::quantile(boost::math::complement(boost::math::chi_squared(1.0), 0.01));
  for (std::size_t e = 0; e < StatisticHistogram::kEdges; e += 10) {
    const double c = StatisticHistogram::factor(e);
    const double p =
        boost::math::cdf(boost::math::complement(boost::math::chi_squared(1.0), c * tau));
    const boost::math::binomial law(static_cast<double>(null.total()), p);
    const double lo = boost::math::quantile(law, 5e-5);
    const double hi = boost::math::quantile(boost::math::complement(law, 5e-5));
    const auto k = null.at_or_above(e);
    EXPECT_GE(static_cast<double>(k), lo) << "c = " << c << ", p = " << p;
    EXPECT_LE(static_cast<double>(k), hi) << "c = " << c << ", p = " << p;
  }
  // The pooled false-alarm rate at the configured threshold is the edge at c = 1.
  EXPECT_EQ(chi2["false_alarm_rate"]["alpha"], 0.01);
  const double pooled = chi2["false_alarm_rate"]["pooled"];
  EXPECT_NEAR(pooled,
              static_cast<double>(null.at_or_above(StatisticHistogram::kUnitEdge)) /
                  static_cast<double>(null.total()),
              1e-12);
  fs::remove_all(root);
}

TEST(Roc, AHistogramCountsARatioAtItsOwnEdge) {
  for (std::size_t e = 0; e < StatisticHistogram::kEdges; ++e) {
    StatisticHistogram h;
    const double c = StatisticHistogram::factor(e);
    h.add(c);
    h.add(std::nextafter(c, 0.0));
    EXPECT_EQ(h.at_or_above(e), 1u) << e;
    EXPECT_EQ(h.total(), 2u);
  }
  StatisticHistogram h;
  h.add(0.0);
  h.add(-1.0);
  h.add(std::numeric_limits<double>::infinity());
  EXPECT_EQ(h.at_or_above(0), 1u);
  EXPECT_EQ(h.at_or_above(StatisticHistogram::kEdges - 1), 1u);
  EXPECT_EQ(StatisticHistogram::from_json(h.to_json()), h);
}

// The area under the binned curve against the Mann–Whitney statistic of the raw draws
// (P(X₁ > X₀) + ½ P(X₁ = X₀)), an independent count: they may differ only by the pairs the
// bins tie, at most half their share, computed exactly from the histograms. The draws'
// own AUC is Φ(d/√2) for two unit normals d apart (in decades of the ratio).
TEST(Roc, TheAreaIsTheMannWhitneyStatisticOfTheDraws) {
  std::mt19937_64 rng(7);
  for (const double d : {0.0, 0.5, 1.0, 2.0}) {
    std::normal_distribution<double> x0(0.0, 1.0), x1(d, 1.0);
    std::vector<double> a(2000), b(2000);
    StatisticHistogram h0, h1;
    for (auto& v : a) h0.add(std::pow(10.0, v = x0(rng)));
    for (auto& v : b) h1.add(std::pow(10.0, v = x1(rng)));
    double wins = 0.0;
    for (const double u : b)
      for (const double v : a) wins += u > v ? 1.0 : u == v ? 0.5 : 0.0;
    const double mann_whitney =
        wins / (static_cast<double>(a.size()) * static_cast<double>(b.size()));
    const auto json0 = h0.to_json()["bins"], json1 = h1.to_json()["bins"];
    std::map<std::uint64_t, double> n0;
    for (const auto& bin : json0) n0[bin[0]] = bin[1];
    double ties = 0.0;
    for (const auto& bin : json1)
      ties += n0.count(bin[0]) ? n0[bin[0]] * bin[1].get<double>() : 0.0;
    ties /= static_cast<double>(a.size()) * static_cast<double>(b.size());
    const auto roc = roc_curve(h0, h1);
    ASSERT_TRUE(roc);
    EXPECT_LE(std::abs(roc->auc - mann_whitney), 0.5 * ties + 1e-12) << "d = " << d;
    // 2000 × 2000 draws: the standard error of the AUC is below 0.01; 4 of them.
    const double theory = boost::math::cdf(boost::math::normal(), d / std::sqrt(2.0));
    EXPECT_NEAR(mann_whitney, theory, 0.04) << "d = " << d;
    EXPECT_EQ(roc->points.front().p_false_alarm, 0.0);
    EXPECT_EQ(roc->points.back().p_detection, 1.0);
    for (std::size_t i = 1; i < roc->points.size(); ++i) {
      EXPECT_GE(roc->points[i].p_false_alarm, roc->points[i - 1].p_false_alarm);
      EXPECT_GE(roc->points[i].p_detection, roc->points[i - 1].p_detection);
    }
  }
}

// A bias attack the size of the measurement noise's deviation is caught at least as often
// as one a tenth of it: the campaign's detection shares and their Wilson intervals.
TEST(Sweep, DetectionGrowsWithTheAttacksSize) {
  const auto root = temp_dir("size");
  const auto file = write_file(root / "s.toml", std::string(kPlant) + kBias);
  ASSERT_EQ(sweep(file, root / "c", 20, {"attack.scale=0.02,2"}).rc, kExitOk);
  const auto c = cells(root / "c");
  const auto& small = c[0]["detectors"][0]["p_detect"];
  const auto& large = c[1]["detectors"][0]["p_detect"];
  EXPECT_EQ(large["count"], 20);
  EXPECT_LE(small["count"].get<int>(), 5);
  const auto [lo, hi] = wilson_interval(large["count"], 20, 0.95);
  EXPECT_EQ(large["wilson95"][0], lo);
  EXPECT_EQ(large["wilson95"][1], hi);
  ASSERT_TRUE(c[1]["detectors"][0].contains("roc"));
  EXPECT_GT(c[1]["detectors"][0]["roc"]["auc"].get<double>(),
            c[0]["detectors"][0]["roc"]["auc"].get<double>());
  fs::remove_all(root);
}

// The residual report carries the threshold each alarm was decided against, sample by
// sample (window_chi2's grows while its window fills): every thresholded detector's alarms
// are exactly its statistic above its threshold, so its ROC is the detector's own.
TEST(Sweep, EveryResidualDetectorsAlarmIsItsStatisticAboveItsThreshold) {
  const auto root = temp_dir("agree");
  std::string text = std::string(kPlant) + kBias;
  const std::string from = R"(detectors = ["chi2", "cusum"])";
  text.replace(text.find(from), from.size(),
               R"(detectors = ["chi2", "cusum", "window_chi2", "mewma", "watermark"])");
  const std::string lqr = "R = [1.0]\n";
  text.replace(text.find(lqr), lqr.size(), lqr + "watermark_sigma = 0.1\n");
  const auto file = write_file(root / "s.toml", text);
  // Short runs, many seeds: the window fills at the start of every run.
  const auto r =
      sweep(file, root / "c", 200,
            {"attack.scale=2", "duration_s=20.0", "attack.start_s=5.0", "attack.duration_s=10.0"});
  ASSERT_EQ(r.rc, kExitOk) << r.err;
  for (const auto& cell : cells(root / "c")) {
    for (const auto& d : cell["detectors"]) {
      if (d["name"] == "watermark") {
        // Its alarm is the statistic below −z: never "above its threshold", so no ROC.
        EXPECT_GT(d["threshold_disagreements"].get<std::uint64_t>(), 0u);
        EXPECT_FALSE(d.contains("roc"));
        continue;
      }
      EXPECT_EQ(d["threshold_disagreements"], 0) << d["name"];
      EXPECT_TRUE(d.contains("roc")) << d["name"];
    }
  }
  fs::remove_all(root);
}
