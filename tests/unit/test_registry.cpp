// The kind registry: names, duplicates, and the unknown-kind message with its suggestion.
#include <gtest/gtest.h>

#include "ncs/core/models.hpp"
#include "ncs/core/registry.hpp"
#include "ncs/core/scenario.hpp"

using namespace ncs;

TEST(Registry, EditDistanceCountsInsertionsDeletionsSubstitutions) {
  EXPECT_EQ(edit_distance("", ""), 0u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(edit_distance("cartpole", "cart_pole"), 1u);
  EXPECT_EQ(edit_distance("cusum", "cusmu"), 2u);  // a transposition is two edits
  EXPECT_EQ(edit_distance("chi2", "chi2"), 0u);
}

TEST(Registry, NearestNameSuggestsOnlyPlausibleTypos) {
  const std::vector<std::string> kinds{"chi2", "window_chi2", "cusum", "mewma"};
  EXPECT_EQ(nearest_name("chi", kinds), "chi2");
  EXPECT_EQ(nearest_name("windowchi2", kinds), "window_chi2");
  EXPECT_EQ(nearest_name("cusmu", kinds), "cusum");
  EXPECT_EQ(nearest_name("kalman", kinds), "");  // 5+ edits from everything: no guess
  EXPECT_EQ(nearest_name("x", {}), "");
}

TEST(Registry, UnknownNameIsRefusedWithKnownOnesAndTheNearest) {
  Registry<int> r("detector");
  r.add("cusum", 1);
  r.add("chi2", 2);
  EXPECT_EQ(r.names(), (std::vector<std::string>{"chi2", "cusum"}));  // sorted
  EXPECT_EQ(r.at("chi2"), 2);
  EXPECT_EQ(r.find("nope"), nullptr);
  try {
    r.at("cusun");
    FAIL() << "accepted an unknown detector";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "unknown detector: 'cusun' is not one of: chi2, cusum (did you mean 'cusum'?)");
  }
  try {
    r.at("watermark");
    FAIL() << "accepted an unknown detector";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown detector: 'watermark' is not one of: chi2, cusum");
  }
}

TEST(Registry, ASecondKindUnderOneNameIsAProgrammingError) {
  Registry<int> r("attack");
  r.add("bias", 1);
  EXPECT_THROW(r.add("bias", 2), std::logic_error);
  EXPECT_THROW(r.add("", 3), std::logic_error);
  EXPECT_EQ(r.at("bias"), 1);
  EXPECT_EQ(r.size(), 1u);
}

TEST(Registry, AddedOrderIsKeptWhenAsked) {
  Registry<int> r("transport", Registry<int>::Order::kAdded);
  r.add("lcm", 0);
  r.add("can", 1);
  r.add("dds", 2);
  EXPECT_EQ(r.names(), (std::vector<std::string>{"lcm", "can", "dds"}));
}

// plant/ registers its models from static initialisers; ncs::core links them whole, so
// a test that only links ncs::core sees every one (a dropped archive member shows here).
TEST(Registry, EveryPlantModelIsRegisteredThroughCore) {
  EXPECT_EQ(model_kinds(), (std::vector<std::string>{"cart_pole", "dc_motor", "double_integrator",
                                                     "linear", "quadruple_tank"}));
  for (const auto& kind : model_kinds()) {
    if (kind == "linear") continue;  // needs its matrices
    EXPECT_EQ(make_model(kind, {})->kind(), kind);
  }
  EXPECT_THROW(make_model("linear", {}), std::invalid_argument);
}

TEST(Registry, ScenarioNamesFileLineKeyAndTheNearestModel) {
  const std::string text = "name = \"t\"\n[plant]\nmodel = \"cartpole\"\nTs = 0.1\n";
  try {
    load_scenario_string(text, "s.toml");
    FAIL() << "accepted an unknown model";
  } catch (const ScenarioError& e) {
    EXPECT_STREQ(e.what(),
                 "s.toml:3: plant.model: 'cartpole' is not one of: cart_pole, dc_motor, "
                 "double_integrator, linear, quadruple_tank (did you mean 'cart_pole'?)");
  }
}

// A key of another model is named as such, where a key of no model is unknown.
TEST(Registry, AnotherModelsKeyIsRefusedAsTheirs) {
  const auto error_of = [](const std::string& text) {
    try {
      load_scenario_string(text, "s.toml");
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string head = "name = \"t\"\n[plant]\nTs = 0.1\n";
  EXPECT_EQ(error_of(head + "model = \"cart_pole\"\nA = [[1.0]]\n"),
            "s.toml:5: plant.A: only for model = \"linear\"");
  EXPECT_EQ(error_of(head + "model = \"dc_motor\"\ng = 9.81\n"),
            "s.toml:5: plant.g: only for model = \"cart_pole\" or \"quadruple_tank\"");
  EXPECT_EQ(error_of(head + "model = \"dc_motor\"\nb = 0.2\nlength = 1\n"),
            "s.toml:6: unknown key 'plant.length'");  // b is the motor's own
}

// The scenario reader names transports as the link factory does, and refuses a key of
// another transport as that transport's.
TEST(Registry, TransportsAreKindsOfTheScenarioReaderToo) {
  const auto error_of = [](const std::string& links) {
    try {
      load_scenario_string(
          "name = \"t\"\n[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n" + links, "s.toml");
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(error_of("[links.sensor]\ntransport = \"dsd\"\n"),
            "s.toml:6: links.sensor.transport: 'dsd' is not one of: lcm, can, dds (did you mean "
            "'dds'?)");
  EXPECT_EQ(error_of("[links.sensor]\ntransport = \"dds\"\niface = \"vcan0\"\n"),
            "s.toml:7: links.sensor.iface: only for transport = \"can\" (this link is \"dds\")");
  EXPECT_EQ(error_of("[links.sensor.dds]\ntopic = \"x\"\n"),
            "s.toml:5: links.sensor.dds: only for transport = \"dds\" (this link is \"lcm\")");
}
