// JsonText writes what nlohmann would have: every double exact on reading back, the same
// types, the same structure, and misuse refused rather than written.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "json_text.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/launch/design_report.hpp"

using ncs::JsonText;

namespace {

double from_bits(std::uint64_t bits) { return std::bit_cast<double>(bits); }

TEST(JsonText, EveryFiniteDoubleReadsBackBitForBit) {
  std::mt19937_64 rng(14);
  std::vector<double> values = {0.0,
                                -0.0,
                                1.0,
                                -1.0,
                                0.1,
                                1e-5,
                                1e21,
                                123456789012345678.0,
                                std::numeric_limits<double>::min(),
                                std::numeric_limits<double>::denorm_min(),
                                std::numeric_limits<double>::max(),
                                -std::numeric_limits<double>::max()};
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  while (values.size() < 200000) {
    const double v = from_bits(rng());
    if (std::isfinite(v)) values.push_back(v);
    values.push_back(unit(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20));
  }
  JsonText j;
  j.begin_array();
  for (const double v : values) j.put(v);
  j.end_array();
  const auto parsed = nlohmann::json::parse(j.text());
  ASSERT_EQ(parsed.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    ASSERT_TRUE(parsed[i].is_number_float()) << i << ": " << parsed[i].dump();
    ASSERT_EQ(std::bit_cast<std::uint64_t>(parsed[i].get<double>()),
              std::bit_cast<std::uint64_t>(values[i]))
        << "value " << i << " written as " << parsed[i].dump();
  }
}

TEST(JsonText, NonFiniteIsNullAndIntegersStayIntegers) {
  JsonText j;
  j.begin_array()
      .put(std::numeric_limits<double>::quiet_NaN())
      .put(std::numeric_limits<double>::infinity())
      .put(-std::numeric_limits<double>::infinity())
      .put(std::int64_t{-7})
      .put(std::numeric_limits<std::uint64_t>::max())
      .put(2.0)
      .end_array();
  EXPECT_EQ(j.text(), "[null,null,null,-7,18446744073709551615,2.0]");
}

TEST(JsonText, TheSameDocumentNlohmannBuilds) {
  ncs::Matrix M(2, 3);
  M << 1, 2.5, -3e-7, 4, 5, 6e300;
  ncs::Vector v(2);
  v << 0.25, -1;
  const ncs::ComplexVector zs = {{1.0, -0.5}, {0.0, 2.0}};
  JsonText j;
  j.begin_object();
  j.field("name", "a \"quoted\"\nname").field("n", 3).field("ok", true).field("none", nullptr);
  j.field("M", M).field("v", v).field("zs", zs).field("empty", ncs::Matrix(0, 2));
  j.field("sub", nlohmann::json{{"b", 1}, {"a", {1, 2}}});
  j.key("nested").begin_object().key("list").begin_array().end_array().end_object();
  j.end_object();
  const nlohmann::json expected = {{"name", "a \"quoted\"\nname"},
                                   {"n", 3},
                                   {"ok", true},
                                   {"none", nullptr},
                                   {"M", {{1.0, 2.5, -3e-7}, {4.0, 5.0, 6e300}}},
                                   {"v", {0.25, -1.0}},
                                   {"zs", {{1.0, -0.5}, {0.0, 2.0}}},
                                   {"empty", nlohmann::json::array()},
                                   {"sub", {{"a", {1, 2}}, {"b", 1}}},
                                   {"nested", {{"list", nlohmann::json::array()}}}};
  EXPECT_EQ(nlohmann::json::parse(j.text()), expected) << j.text();
}

TEST(JsonText, MisuseIsRefusedNotWritten) {
  {
    JsonText j;
    j.begin_object();
    EXPECT_THROW(j.put(1.0), std::logic_error);  // a value without its key
    j.key("a");
    EXPECT_THROW(j.key("b"), std::logic_error);      // two keys in a row
    EXPECT_THROW(j.end_object(), std::logic_error);  // a key without its value
    j.put(1.0);
    EXPECT_THROW(j.end_array(), std::logic_error);   // the wrong close
    EXPECT_THROW((void)j.text(), std::logic_error);  // still open
    j.end_object();
    EXPECT_EQ(j.text(), "{\"a\":1.0}");
    EXPECT_THROW(j.begin_array(), std::logic_error);  // a second document
  }
  {
    JsonText j;
    EXPECT_THROW(j.put(1.0), std::logic_error);  // a document is an object or an array
    j.begin_array();
    EXPECT_THROW(j.key("a"), std::logic_error);  // a key in an array
  }
}

// The design's own matrices come back exactly from `ncs design --json`'s text.
TEST(JsonText, DesignJsonCarriesTheDesignExactly) {
  const ncs::Scenario s = ncs::default_scenario();
  const ncs::SystemDesign d = ncs::design_system(s);
  const auto j = nlohmann::json::parse(ncs::design_to_json(s, d));
  EXPECT_EQ(j.at("n").get<std::int64_t>(), d.discrete.n());
  EXPECT_TRUE(j.at("n").is_number_integer());
  for (const auto& [name, M] : {std::pair{"K", &d.K}, std::pair{"Ad", &d.discrete.A},
                                std::pair{"P_prior", &d.observer.P_prior}}) {
    const auto& rows = j.at(name);
    ASSERT_EQ(rows.size(), static_cast<std::size_t>(M->rows())) << name;
    for (Eigen::Index r = 0; r < M->rows(); ++r)
      for (Eigen::Index c = 0; c < M->cols(); ++c)
        EXPECT_EQ(rows[r][c].get<double>(), (*M)(r, c)) << name << "(" << r << ", " << c << ")";
  }
  EXPECT_EQ(j.at("stationary_covariance").at("nominal").at("joint").size(),
            static_cast<std::size_t>(d.stationary_nominal.joint.rows()));
}

}  // namespace
