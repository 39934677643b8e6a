// Scenario validation: every kind of bad input is refused with its key path and line.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "ncs/core/scenario.hpp"

using namespace ncs;

namespace {

const char* kGood = R"(
name = "t"
duration_s = 1.0
[plant]
model = "double_integrator"
Ts = 0.1
W = [1e-4, 1e-4]
V = [1e-2]
[controller]
kind = "lqr"
Q = [[1.0, 0.0], [0.0, 1.0]]
R = [1.0]
)";

// Runs the loader and returns the error text (empty when it loaded).
std::string error_of(const std::string& text, const std::vector<ScenarioOverride>& set = {}) {
  try {
    load_scenario_string(text, "s.toml", set);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

// kGood with one fragment replaced.
std::string good_with(const std::string& from, const std::string& to) {
  std::string t = kGood;
  t.replace(t.find(from), from.size(), to);
  return t;
}

void expect_error(const std::string& text, const std::string& prefix, const std::string& fragment) {
  const auto e = error_of(text);
  ASSERT_FALSE(e.empty()) << "accepted:\n" << text;
  EXPECT_EQ(e.rfind(prefix, 0), 0u) << e;
  EXPECT_NE(e.find(fragment), std::string::npos) << e;
}

}  // namespace

TEST(Scenario, GoodScenarioLoads) {
  const auto s = load_scenario_string(kGood, "s.toml");
  EXPECT_EQ(s.plant.model, "double_integrator");
  EXPECT_EQ(s.samples(), 10u);
  EXPECT_EQ(s.controller.Q.rows(), 2);
  EXPECT_TRUE(s.plant.W.isApprox(1e-4 * Matrix::Identity(2, 2)));  // a vector is the diagonal
  EXPECT_TRUE(s.estimator.V.isApprox(s.plant.V));                  // defaults to the plant's
}

TEST(Scenario, UnknownKeyNamesPathAndLine) {
  std::string t = kGood;
  t += "Rr = 3\n";  // lands in [controller], line 13
  expect_error(t, "s.toml:13:", "unknown key 'controller.Rr'");
  expect_error("colour = 1\n[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n",
               "s.toml:1:", "unknown key 'colour'");
}

TEST(Scenario, WrongTypeNamesPathAndLine) {
  expect_error(good_with("Ts = 0.1", "Ts = \"fast\""),
               "s.toml:6:", "plant.Ts: expected a number, got a string");
  expect_error(good_with("kind = \"lqr\"", "kind = \"pid\""),
               "s.toml:10:", "controller.kind: 'pid' is not one of: lqr, place");
}

TEST(Scenario, WrongMatrixSizeNamesPathAndLine) {
  expect_error(good_with("Q = [[1.0, 0.0], [0.0, 1.0]]", "Q = [[1.0, 0.0, 0.0]]"),
               "s.toml:11:", "controller.Q: expected a 2x2 matrix, got 1x3");
  expect_error(good_with("V = [1e-2]", "V = [1e-2, 1e-2]"),
               "s.toml:8:", "plant.V: expected a 1x1 matrix");
}

TEST(Scenario, BadValuesAreRefused) {
  expect_error(good_with("W = [1e-4, 1e-4]", "W = [[1.0, 2.0], [2.0, 1.0]]"),
               "s.toml:7:", "positive semi-definite");
  expect_error(good_with("Ts = 0.1", "Ts = -0.1"), "s.toml:6:", "plant.Ts: must be > 0");
  expect_error("[plant]\nmodel = \"warp_drive\"\nTs = 0.1\n",
               "s.toml:2:", "plant.model: 'warp_drive' is not one of");
  expect_error("name = \"x\"\n", "s.toml:", "a [plant] table is required");
  expect_error("[plant\nmodel = 1\n", "s.toml:1:", "TOML syntax error");
  // A table header whose key starts with no key character breaks an assumption toml++
  // states (TOML_ASSERT_ASSUME in parse_key), undefined under Clang: core/src/toml_library.cpp.
  for (const char* header : {"[!]\n", "[[?]]\n", "[ #]\n", "[plant]\n[\n"})
    expect_error(header, "s.toml:", "TOML syntax error");
}

// toml++ 3.3 reaches undefined behaviour when it asks whether U+00A1..U+0499 is whitespace,
// so non-ASCII text is accepted only where it never asks: comments and one-line strings.
TEST(Scenario, NonAsciiTextIsReadOnlyInCommentsAndOneLineStrings) {
  EXPECT_EQ(load_scenario_string(good_with("name = \"t\"", "name = \"t\" # \u03c3 \u00d7 \u00a1"),
                                 "s.toml")
                .name,
            "t");
  EXPECT_EQ(load_scenario_string("\xEF\xBB\xBF" + std::string(kGood), "s.toml").name, "t");
  // Read exactly (no name may hold it, and the refusal shows what was read).
  expect_error(good_with("name = \"t\"", "name = \"caf\u00e9 \u00a1\\u00d7\""),
               "s.toml:2:", "name: 'caf\u00e9 \u00a1\u00d7' is not a run name");
  expect_error(good_with("name = \"t\"", "name = '\u00a1\\u00d7'"),
               "s.toml:2:", "name: '\u00a1\\u00d7' is not a run name");
  // Where whitespace or a value's end may stand (the fuzzer's finding), in a key, in a
  // bare key, in a multi-line string, and bytes that are not UTF-8.
  expect_error(good_with("Ts = 0.1", "Ts = 0.1\u00a1"),
               "s.toml:6:", "non-ASCII character U+00A1 at column 9 where TOML allows only ASCII");
  expect_error(good_with("Ts = 0.1", "Ts =\u00a10.1"), "s.toml:6:", "U+00A1 at column 5");
  expect_error(good_with("Ts = 0.1", "\"T\u00e9\" = 0.1"),
               "s.toml:6:", "U+00E9 at column 3 in a key");
  expect_error(good_with("Ts = 0.1", "T\u00e9 = 0.1"), "s.toml:6:", "U+00E9 at column 2");
  expect_error(good_with("name = \"t\"", "name = \"\"\"\n\u00a1\"\"\""),
               "s.toml:", "U+00A1 at column 1 in a multi-line string");
  expect_error(good_with("name = \"t\"", "name = \"\"\"a\\\n  \u00a1\"\"\""),
               "s.toml:", "in a multi-line string");
  // A stand-in legal in a number would read "0\u00e91" as 0x1; one merged into a key
  // defined before it would escape the key's check.
  expect_error(good_with("Ts = 0.1", "Ts = 0\u00e91"), "s.toml:6:", "U+00E9 at column 7 where");
  expect_error(good_with("name = \"t\"", "name = \"t\"\n\"?\".a = 1\n\"\u00e9\".b = 2"),
               "s.toml:4:", "U+00E9 at column 2 in a key");
  expect_error(good_with("name = \"t\"", "x = { a = 1, \"\u00e9\".b = 2 }"),
               "s.toml:2:", "U+00E9 at column 15 in a key");
  expect_error(good_with("Ts = 0.1", "Ts = 0.1\n\u0080"),
               "s.toml:7:", "U+0080 at column 1 where TOML allows only ASCII");
  expect_error(good_with("Ts = 0.1", "Ts = 0.1 # \xFF"), "s.toml:6:", "not UTF-8 text (byte 0xFF");
  expect_error(good_with("Ts = 0.1", "Ts = 0.1 # \xED\xA0\x80"), "s.toml:6:", "not UTF-8");
  expect_error(good_with("Ts = 0.1", "Ts = 0.1 # \xC0\xAF"), "s.toml:6:", "not UTF-8");
  expect_error(good_with("Ts = 0.1", "Ts = 0.1 # \xE2\x82"), "s.toml:6:", "not UTF-8");
}

TEST(ScenarioOverride, NonAsciiValuesAreReadAsInAFile) {
  EXPECT_EQ(error_of(kGood, {parse_override("name=\"\u00a1\"")}),
            "--set name=\"\u00a1\": name: '\u00a1' is not a run name (1..100 letters, digits, "
            "'_', '-' and '.', not starting with '.')");
  EXPECT_THROW(parse_override("plant.Ts=0.1\u00a1"), ScenarioError);
  EXPECT_THROW(parse_override_list("plant.Ts=0.1,\u00a1"), ScenarioError);
}

TEST(Scenario, ModelParametersAreValidated) {
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nM = [1.0, 2.0]\n",
               "s.toml:4:", "plant.M: expected 1 numbers, got 2");
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nlength = 1.0\n",
               "s.toml:4:", "unknown key 'plant.length'");
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nx0 = [0, 0, 2.0, 0]\n",
               "s.toml:", "the pole fell");
  expect_error("[plant]\nmodel = \"quadruple_tank\"\nsetting = \"P0\"\nTs = 1\n",
               "s.toml:3:", "plant.setting: 'P0' is not one of: P-, P+");
}

TEST(Scenario, LinearModelNeedsConsistentMatrices) {
  expect_error(
      "[plant]\nmodel = \"linear\"\nTs = 0.1\nA = [[1.0, 0.0], [0.0, 1.0]]\nB = [[1.0]]\nC = "
      "[[1.0, 0.0]]\n",
      "s.toml:5:", "plant.B: expected a matrix with 2 rows, got 1x1");
  const auto s = load_scenario_string(
      "[plant]\nmodel = \"linear\"\ndiscrete = true\nTs = 0.1\nA = [[1.1, 0.1], [0.0, 0.9]]\n"
      "B = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n",
      "s.toml");
  EXPECT_TRUE(s.model->discrete());
}

TEST(Scenario, DefaultScenarioLoads) {
  const auto s = default_scenario();
  EXPECT_EQ(s.plant.model, "cart_pole");
  EXPECT_EQ(s.name, "cart_pole");
}

TEST(Scenario, LinksAreValidated) {
  const std::string base = "[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n";
  expect_error(base + "[links.sensor.impair]\nloss = 1.5\n",
               "s.toml:5:", "links.sensor.impair.loss: must be in [0, 1], got 1.5");
  expect_error(base + "[links.sensor.impair]\nlost = 0.1\n",
               "s.toml:5:", "unknown key 'links.sensor.impair.lost'");
  expect_error(base + "[links.sensor]\ntransport = \"pigeon\"\n",
               "s.toml:5:", "links.sensor.transport: 'pigeon' is not one of: lcm");
  expect_error(base + "[links.radio]\nchannel = \"X\"\n", "s.toml:4:", "unknown key 'links.radio'");
  const auto s = load_scenario_string(
      base +
          "[links.actuation.impair]\ndelay_ms = 20\njitter = \"normal\"\njitter_ms = 2\n"
          "burst = { p_good_bad = 0.01, p_bad_good = 0.5 }\n",
      "s.toml");
  EXPECT_DOUBLE_EQ(s.links.actuation.impair.delay_s, 0.02);
  EXPECT_EQ(s.links.actuation.impair.jitter, JitterDistribution::kNormal);
  ASSERT_TRUE(s.links.actuation.impair.burst.has_value());
  EXPECT_DOUBLE_EQ(s.links.actuation.impair.burst->p_bad_good, 0.5);
  EXPECT_DOUBLE_EQ(s.links.sensor.impair.late_after_s, 0.1);  // defaults to Ts
  EXPECT_EQ(s.links.sensor.channel, "NCS_SENSOR");
}

// Bounded input (issue 11, item 5): each refusal names the file, the line and the key.

TEST(ScenarioBounds, NonFiniteNumbersAreRefusedAtTheirKey) {
  expect_error(good_with("Q = [[1.0, 0.0], [0.0, 1.0]]", "Q = [[nan, 0.0], [0.0, 1.0]]"),
               "s.toml:11:", "controller.Q: must be a finite number, got nan");
  expect_error(good_with("R = [1.0]", "R = [inf]"),
               "s.toml:12:", "controller.R: must be a finite number, got inf");
  expect_error(good_with("W = [1e-4, 1e-4]", "W = [1e-4, -inf]"),
               "s.toml:7:", "plant.W: must be a finite number, got -inf");
  expect_error(good_with("kind = \"lqr\"\nQ = [[1.0, 0.0], [0.0, 1.0]]\nR = [1.0]",
                         "kind = \"place\"\npoles = [0.5, [nan, 0.1]]"),
               "s.toml:11:", "controller.poles: must be a finite number, got nan");
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nl = nan\n",
               "s.toml:4:", "plant.l: must be a finite number, got nan");
  expect_error(good_with("duration_s = 1.0", "duration_s = inf"),
               "s.toml:3:", "duration_s: must be a finite number, got inf");
}

// toml++ is built here with std::from_chars for floats (core/src/toml_library.cpp): every
// number a scenario writes must read as the correctly rounded double, as strtod reads it,
// and one outside the doubles is refused at its line.
TEST(ScenarioBounds, NumbersReadAsStrtodReadsThem) {
  std::mt19937_64 rng(20261223);
  std::string doc = "v = [";
  std::vector<std::string> texts;
  for (int i = 0; i < 20000; ++i) {
    double v = 0.0;
    do {
      const std::uint64_t bits = rng();
      std::memcpy(&v, &bits, sizeof v);
    } while (!std::isfinite(v));
    // Round trip, short and subnormal-range spellings; TOML wants a digit before the point.
    const int digits[] = {17, 16, 10, 6, 3};
    texts.push_back(fmt::format("{:.{}e}", v, digits[i % 5]));
    doc += texts.back() + (i + 1 < 20000 ? ", " : "]\n");
  }
  const toml::table t = toml::parse(std::string_view{doc}, std::string_view{"numbers.toml"});
  const toml::array& a = *t["v"].as_array();
  ASSERT_EQ(a.size(), texts.size());
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const double want = std::strtod(texts[i].c_str(), nullptr);
    const double got = a[i].value<double>().value();
    ASSERT_EQ(std::memcmp(&want, &got, sizeof want), 0) << texts[i];
  }
  expect_error(good_with("R = [1.0]", "R = [1e400]"), "s.toml:12:", "TOML syntax error");
  expect_error(good_with("R = [1.0]", "R = [-1e400]"), "s.toml:12:", "TOML syntax error");
}

TEST(ScenarioBounds, PhysicalParametersAreValidatedPerModel) {
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nl = -1\n",
               "s.toml:4:", "plant.l: hinge to pole centre of mass must be > 0 m, got -1");
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nM = 0\n",
               "s.toml:4:", "plant.M: cart mass must be > 0 kg, got 0");
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nb = -0.1\n",
               "s.toml:4:", "plant.b: cart friction must be >= 0");
  expect_error("[plant]\nmodel = \"double_integrator\"\nTs = 0.01\nmass = -2\n",
               "s.toml:4:", "plant.mass: moving mass must be > 0 kg");
  expect_error("[plant]\nmodel = \"dc_motor\"\nTs = 0.01\nL = 0\n",
               "s.toml:4:", "plant.L: armature inductance must be > 0 H");
  expect_error("[plant]\nmodel = \"quadruple_tank\"\nTs = 1\ngamma = [0.7, 1.2]\n", "s.toml:4:",
               "plant.gamma: valve splits gamma1, gamma2 (default from the "
               "setting) [1] must be in (0, 1), got 1.2");
  expect_error("[plant]\nmodel = \"quadruple_tank\"\nTs = 1\narea = [28, 32, 0, 32]\n",
               "s.toml:4:", "plant.area: tank cross-sections A1..A4 [2] must be > 0 cm^2");
  // The bounds admit the shipped values.
  EXPECT_EQ(error_of("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nI = 0\nb = 0\n"), "");
}

TEST(ScenarioBounds, FloatToIntegerConversionsAreBounded) {
  expect_error(good_with("duration_s = 1.0", "duration_s = 1e30"),
               "s.toml:3:", "duration_s: must be <= 1e+07 s, got 1e+30");
  expect_error(good_with("Ts = 0.1", "Ts = 1e-300"),
               "s.toml:6:", "plant.Ts: must be in [1e-06, 3600] s, got 1e-300");
  expect_error(good_with("Ts = 0.1", "Ts = 1e6"), "s.toml:6:", "plant.Ts: must be in");
  const std::string base = "[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n";
  expect_error(base + "[links.sensor.impair]\ndelay_ms = 1e30\n",
               "s.toml:5:", "links.sensor.impair.delay_ms: must be in [0, 1e+10] ms, got 1e+30");
  expect_error(base + "[links.actuation.impair]\nlate_after_ms = -1\n",
               "s.toml:5:", "links.actuation.impair.late_after_ms: must be in [0,");
  expect_error(base + "actuation_timeout_s = 1e300\n",
               "s.toml:4:", "plant.actuation_timeout_s: must be in [0, 1e+07] s");
  expect_error(base + "[controller]\nalarm_hold_s = 1e20\n",
               "s.toml:5:", "controller.alarm_hold_s: must be in [0, 1e+07] s");
  expect_error(
      "duration_s = 10\n" + base + "[attack]\nkind = \"bias\"\nbias = [1]\nduration_s = 1e30\n",
      "s.toml:8:", "attack.duration_s: must be in [0, 1e+07] s");
}

TEST(ScenarioBounds, SampleCountIsCappedBeforeAnythingRuns) {
  const std::string plant = "[plant]\nmodel = \"double_integrator\"\nTs = 0.001\n";
  expect_error("duration_s = 1e4\n" + plant, "s.toml:1:",
               "duration_s: duration_s / Ts = 1e+07 samples, above the cap of 1000000 (raise it "
               "with max_samples");
  // The cap is the scenario's to raise, within its own bound.
  const auto s =
      load_scenario_string("duration_s = 1e4\nmax_samples = 20000000\n" + plant, "s.toml");
  EXPECT_EQ(s.samples(), 10'000'000u);
  expect_error("max_samples = 0\n" + plant, "s.toml:1:", "max_samples: must be 1..1000000000");
  expect_error("max_samples = 1.5\n" + plant, "s.toml:1:", "max_samples: expected an integer");
}

TEST(ScenarioBounds, TheNameIsOneRunDirectoryComponent) {
  for (const char* bad : {"../x", "/", "", "a/b", ".hidden", "..", "x y"}) {
    SCOPED_TRACE(bad);
    expect_error(good_with("name = \"t\"", fmt::format("name = \"{}\"", bad)),
                 "s.toml:2:", "name: '" + std::string(bad) + "' is not a run name");
  }
  expect_error(good_with("name = \"t\"", "name = \"" + std::string(101, 'a') + "\""),
               "s.toml:2:", "is not a run name");
  EXPECT_EQ(load_scenario_string(good_with("name = \"t\"", "name = \"qt_P-1.5\""), "s.toml").name,
            "qt_P-1.5");
}

TEST(ScenarioBounds, ChannelNamesAreValidForLcmAndUniquePerLink) {
  const std::string base = "[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n";
  expect_error(base + "[links.sensor]\nchannel = \"\"\n",
               "s.toml:5:", "links.sensor.channel: '' is not an LCM channel name");
  expect_error(base + "[links.sensor]\nchannel = \"" + std::string(300, 'A') + "\"\n",
               "s.toml:5:", "is not an LCM channel name (1..54 letters");
  expect_error(base + "[links.sensor]\nchannel = \"" + std::string(55, 'A') + "\"\n",
               "s.toml:5:", "is not an LCM channel name");
  EXPECT_EQ(error_of(base + "[links.sensor]\nchannel = \"" + std::string(54, 'A') + "\"\n"), "");
  expect_error(base + "[links.sensor]\nchannel = \"A.*\"\n",
               "s.toml:5:", "links.sensor.channel: 'A.*' is not an LCM channel name");
  expect_error(base + "[links.estimate]\nchannel = \"NCS_SENSOR\"\n", "s.toml:5:",
               "links.estimate.channel: 'NCS_SENSOR' collides with link sensor's channel");
  // Defaults clash too: the sensor link taking the estimate link's default name.
  expect_error(base + "[links.sensor]\nchannel = \"NCS_ESTIMATE\"\n", "s.toml:",
               "links.estimate.channel: 'NCS_ESTIMATE' collides with link sensor's channel");
  expect_error(base + "[links.actuation]\nchannel = \"NCS_HEARTBEAT\"\n", "s.toml:5:",
               "links.actuation.channel: 'NCS_HEARTBEAT' is taken by the run protocol's");
  expect_error(base + "[links.actuation]\nchannel = \"NCS_SENSOR_UPSTREAM\"\n",
               "s.toml:5:", "collides with link sensor's channel 'NCS_SENSOR'");
}

// Runs load_scenario_file and returns the error text (empty when it loaded).
std::string file_error_of(const std::string& path) {
  try {
    load_scenario_file(path);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

TEST(ScenarioBounds, TheScenarioIsARegularFileUnderTheSizeCap) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / fmt::format("ncs-scenario-{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  EXPECT_EQ(file_error_of(dir.string()),
            dir.string() + ": a scenario is a regular file, this is a directory");
  EXPECT_EQ(file_error_of("/dev/zero"),
            "/dev/zero: a scenario is a regular file, this is a character device");
  const std::string fifo = (dir / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(file_error_of(fifo), fifo + ": a scenario is a regular file, this is a FIFO");
  const std::string big = (dir / "big.toml").string();
  {
    std::ofstream f(big);
    f << kGood << '#' << std::string(1 << 20, 'x') << '\n';
  }
  EXPECT_NE(file_error_of(big).find("above the scenario size cap of 1048576 bytes"),
            std::string::npos);
  EXPECT_NE(file_error_of((dir / "absent.toml").string()).find("cannot open scenario file"),
            std::string::npos);
  const std::string good = (dir / "good.toml").string();
  {
    std::ofstream f(good);
    f << kGood;
  }
  EXPECT_EQ(file_error_of(good), "");
  fs::remove_all(dir);
}

TEST(ScenarioBounds, EveryModelsDefaultsLieInTheirOwnRanges) {
  const auto& models = model_registry();
  ASSERT_FALSE(models.names().empty());
  int bounded = 0;
  for (const auto& name : models.names()) {
    for (const auto& spec : models.at(name).parameters) {
      if (!spec.range.describe().empty()) ++bounded;
      for (Eigen::Index i = 0; i < spec.default_value.size(); ++i)
        EXPECT_TRUE(spec.range.contains(spec.default_value(i)))
            << name << "." << spec.name << " = " << spec.default_value(i) << " is not "
            << spec.range.describe();
    }
  }
  EXPECT_GE(bounded, 20);  // every physical parameter of the shipped models carries one
}

// `--set KEY=VALUE`: a scenario key by its path, as if the file said so.
TEST(ScenarioOverride, SetsAKeyAndCreatesTheTablesItsPathNeeds) {
  const Scenario base = load_scenario_string(kGood, "s.toml");
  EXPECT_DOUBLE_EQ(base.links.sensor.impair.loss, 0.0);
  const Scenario s = load_scenario_string(
      kGood, "s.toml",
      {parse_override("links.sensor.impair.loss=0.25"), parse_override("plant.Ts=0.05"),
       parse_override("name=\"t2\""), parse_override("plant.Ts=0.02")});
  EXPECT_DOUBLE_EQ(s.links.sensor.impair.loss, 0.25);
  EXPECT_DOUBLE_EQ(s.plant.Ts, 0.02);  // in order: the last one wins
  EXPECT_EQ(s.name, "t2");
}

TEST(ScenarioOverride, ARefusedValueNamesItsSetOption) {
  const auto error = [](const std::string& set) {
    try {
      load_scenario_string(kGood, "s.toml", {parse_override(set)});
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error("plant.Ts=-1"), "--set plant.Ts=-1: plant.Ts: must be > 0, got -1");
  EXPECT_EQ(error("plant.Tss=0.1"), "--set plant.Tss=0.1: unknown key 'plant.Tss'");
  EXPECT_EQ(error("plant.x0=[1.0]"), "--set plant.x0=[1.0]: plant.x0: expected 2 numbers, got 1");
  EXPECT_EQ(error("plant.Ts.x=1"), "--set plant.Ts.x=1: plant.Ts is a value, not a table");
  // The file's own errors still name the file and line.
  try {
    load_scenario_string(std::string(kGood) + "bogus = 1\n", "s.toml",
                         {parse_override("plant.Ts=0.05")});
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_STREQ(e.what(), "s.toml:13: unknown key 'controller.bogus'");
  }
}

TEST(ScenarioOverride, TheTextIsOneKeyAndOneValue) {
  const auto refused = [](const std::string& text) {
    try {
      parse_override(text);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused("plant.Ts"), "");
  EXPECT_NE(refused("plant.Ts="), "");
  EXPECT_NE(refused("=1"), "");
  EXPECT_NE(refused("plant..Ts=1"), "");
  EXPECT_NE(refused("plant.T s=1"), "");
  EXPECT_NE(refused("plant.Ts=0.1 x = 2"), "");          // a second key
  EXPECT_NE(refused("plant.Ts=0.1\n[controller]"), "");  // a second table
  EXPECT_NE(refused("plant.Ts=nope"), "");               // not TOML
  EXPECT_EQ(refused("attack.bias=[0.01, 0.0]"), "");
}

TEST(ScenarioOverride, AListSplitsAsTomlSplitsAnArray) {
  const auto list = parse_override_list("attack.bias=[0.01, 0.0],[0.02,0], [0.5 , 1]");
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0].value, "[0.01, 0.0]");
  EXPECT_EQ(list[1].value, "[0.02,0]");
  EXPECT_EQ(list[2].value, "[0.5 , 1]");
  const auto names = parse_override_list("monitor.detectors=[\"chi2\", \"cusum\"],[\"a,b\"]");
  ASSERT_EQ(names.size(), 2u);
  EXPECT_EQ(names[1].value, "[\"a,b\"]");
  EXPECT_EQ(parse_override_list("plant.Ts=0.1").size(), 1u);
  // Columns are code points, the text is bytes.
  const auto utf8 = parse_override_list("name=\"é\",\"x\",\"ü€\"");
  ASSERT_EQ(utf8.size(), 3u);
  EXPECT_EQ(utf8[0].value, "\"é\"");
  EXPECT_EQ(utf8[1].value, "\"x\"");
  EXPECT_EQ(utf8[2].value, "\"ü€\"");
  EXPECT_EQ(parse_override_list("plant.Ts=0.1,").size(), 1u);  // TOML allows the comma
  EXPECT_THROW(parse_override_list("plant.Ts=,0.1"), ScenarioError);
  EXPECT_THROW(parse_override_list("plant.Ts=0.1]"), ScenarioError);
}

TEST(ScenarioOverride, TheAppliedTextLoadsAsTheSameScenario) {
  const std::vector<ScenarioOverride> set = {parse_override("links.sensor.impair.loss=0.1"),
                                             parse_override("plant.V=[0.0123456789]")};
  const Scenario direct = load_scenario_string(kGood, "s.toml", set);
  const Scenario via_text = load_scenario_string(apply_overrides(kGood, "s.toml", set), "c.toml");
  EXPECT_EQ(via_text.links.sensor.impair.loss, direct.links.sensor.impair.loss);
  EXPECT_EQ(via_text.plant.V, direct.plant.V);  // bit for bit: the shortest round-trip form
  EXPECT_EQ(via_text.plant.W, direct.plant.W);
}

// The write-back of --set (a run directory's scenario.toml) once went through toml++'s
// formatter, which casts log10 of a float below 1 to size_t when it measures an array.
TEST(ScenarioOverride, TheAppliedTextKeepsEveryValue) {
  const std::string text = std::string(kGood) + "[links.sensor.impair]\nloss = 5e-324\n";
  const ScenarioOverride w = parse_override("plant.W=[1e-300, 0.5]");
  const std::string applied = apply_overrides(text, "s.toml", {w});
  const Scenario via_text = load_scenario_string(applied, "c.toml");
  EXPECT_EQ(via_text.plant.W, load_scenario_string(text, "s.toml", {w}).plant.W);
  EXPECT_EQ(via_text.links.sensor.impair.loss, 5e-324);
  EXPECT_NE(applied.find("\n[links.sensor.impair]\nloss = 5e-324\n"), std::string::npos) << applied;
  EXPECT_NE(applied.find("\nW = [1e-300, 0.5]\n"), std::string::npos) << applied;
  EXPECT_EQ(apply_overrides(applied, "c.toml", {}), applied);  // a fixed point
  // TOML the schema would refuse is still written back as read.
  const std::string odd = apply_overrides(
      "s = \"caf\u00e9 \\\"q\\\" \\t\"\n\"a.b\" = { c = [1, -0.0, 1e+20, nan, -inf, {}] }\n"
      "d = 1979-05-27\n",
      "o.toml", {});
  EXPECT_EQ(odd,
            "d = 1979-05-27\ns = \"caf\u00e9 \\\"q\\\" \\u0009\"\n\n[\"a.b\"]\n"
            "c = [1, -0.0, 1e+20, nan, -inf, {}]\n");
  EXPECT_EQ(apply_overrides(odd, "o.toml", {}), odd);
}

TEST(ScenarioOverride, AttackScaleRunsTheAttackAsItsSweepFactor) {
  const std::string attacked =
      std::string(kGood) + "[attack]\nkind = \"bias\"\nstart_s = 0.5\nbias = [0.4]\n";
  const Scenario s =
      load_scenario_string(attacked, "s.toml", {parse_override("attack.scale=0.25")});
  ASSERT_TRUE(s.attack);
  const Scenario base = load_scenario_string(attacked, "s.toml");
  EXPECT_EQ(s.attack->bias, base.attack->scaled(0.25).bias);
  EXPECT_DOUBLE_EQ(s.attack->bias(0), 0.1);
  EXPECT_THROW(load_scenario_string(attacked, "s.toml", {parse_override("attack.scale=-1")}),
               ScenarioError);
  EXPECT_THROW(load_scenario_string(attacked, "s.toml", {parse_override("attack.scale=inf")}),
               ScenarioError);
  EXPECT_THROW(load_scenario_string(attacked, "s.toml", {parse_override("attack.scale=1e300")}),
               ScenarioError);
}
