// msgs/ncs.dbc describes what the codec puts on the wire for the built-in cart-pole: every
// message and signal (named from the model, with its unit) is checked against frames the
// Encoder really produces, and the file is what `ncs dbc` writes. A scenario's own DBC follows
// its ids, scaling and frame format, and names the attacker's upstream block.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <bit>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "ncs/can/can_sample_channel.hpp"
#include "ncs/can/codec.hpp"
#include "ncs/can/dbc.hpp"
#include "ncs/core/scenario.hpp"

using namespace ncs;
using namespace ncs::can;
using transport::SampleKind;
using transport::SampleShape;

namespace {

struct Signal {
  int start = 0, length = 0;
  bool little_endian = true, is_signed = false, is_float = false;
  double factor = 1.0;
  std::string unit;
};
struct Message {
  std::string name;
  int length = 0;
  bool fd = false;
  std::map<std::string, Signal> signals;
};

std::string read_shipped_dbc() {
  std::ifstream in(std::string(NCS_SOURCE_DIR) + "/msgs/ncs.dbc");
  EXPECT_TRUE(in) << "msgs/ncs.dbc missing";
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::map<std::uint32_t, Message> parse_dbc(const std::string& text) {
  std::istringstream in(text);
  const std::regex bo(R"(^BO_ (\d+) (\w+): (\d+) \w+)");
  const std::regex sg(
      R"re(^ SG_ (\w+) : (\d+)\|(\d+)@([01])([+-]) \(([-0-9.eE+]+),([-0-9.eE+]+)\) \[[^\]]*\] "([^"]*)")re");
  const std::regex fd(R"(^BA_ "VFrameFormat" BO_ (\d+) 14;)");
  const std::regex vt(R"(^SIG_VALTYPE_ (\d+) (\w+) : 1;)");
  std::map<std::uint32_t, Message> out;
  std::uint32_t current = 0;
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, bo)) {
      current = static_cast<std::uint32_t>(std::stoul(m[1]));
      out[current] = Message{m[2], std::stoi(m[3]), false, {}};
    } else if (std::regex_search(line, m, sg)) {
      out[current].signals[m[1]] = Signal{
          std::stoi(m[2]), std::stoi(m[3]), m[4] == "1", m[5] == "-", false, std::stod(m[6]), m[8]};
    } else if (std::regex_search(line, m, fd)) {
      out[static_cast<std::uint32_t>(std::stoul(m[1]))].fd = true;
    } else if (std::regex_search(line, m, vt)) {
      out[static_cast<std::uint32_t>(std::stoul(m[1]))].signals[m[2]].is_float = true;
    }
  }
  return out;
}

// Raw value of a signal in a frame, as a DBC reader extracts it.
std::uint64_t extract(const Frame& f, const Signal& s) {
  std::uint64_t v = 0;
  if (s.little_endian) {
    for (int i = 0; i < s.length; ++i) {
      const int bit = s.start + i;
      v |= static_cast<std::uint64_t>((f.data[static_cast<std::size_t>(bit / 8)] >> (bit % 8)) & 1u)
           << i;
    }
  } else {  // Motorola: start is the MSB, counting down within a byte, then into the next byte
    int bit = s.start;
    for (int i = 0; i < s.length; ++i) {
      v = (v << 1) | ((f.data[static_cast<std::size_t>(bit / 8)] >> (bit % 8)) & 1u);
      bit = (bit % 8 == 0) ? bit + 15 : bit - 1;
    }
  }
  return v;
}

struct Case {
  SampleKind kind;
  std::uint32_t classic_base, fd_base;
  std::vector<std::string> names, units;  // the elements a then b, as the cart-pole names them
};

constexpr SampleShape kCartPole{4, 1, 2};

}  // namespace

TEST(CanDbc, EveryFrameAndSignalOfTheCartPoleMatchesTheEncoder) {
  const auto dbc = parse_dbc(read_shipped_dbc());
  // Classic: sensor 2 frames, estimate 3, actuation 1; FD: one frame each.
  ASSERT_EQ(dbc.size(), 9u);
  const Case cases[] = {
      {SampleKind::kActuation, 0x100, 0x180, {"F"}, {"N"}},
      {SampleKind::kSensor, 0x110, 0x190, {"x", "theta", "F_applied"}, {"m", "rad", "N"}},
      {SampleKind::kEstimate,
       0x120,
       0x1A0,
       {"x_hat", "xdot_hat", "theta_hat", "thetadot_hat"},
       {"m", "m/s", "rad", "rad/s"}},
  };
  for (const Case& c : cases) {
    for (const bool fd : {false, true}) {
      CanLinkConfig cfg;
      cfg.fd = fd;
      cfg.base_id = fd ? c.fd_base : c.classic_base;
      Encoder enc(LinkLayout(cfg, c.kind, kCartPole), std::nullopt);
      transport::LinkSample s = transport::empty_sample(c.kind);
      transport::header_of(s).k = 0x1234;
      transport::header_of(s).flags = 0x5;
      const int na = enc.layout().elements_a(), nb = enc.layout().elements_b();
      ASSERT_EQ(static_cast<std::size_t>(na + nb), c.names.size());
      const auto vectors = transport::vectors_of(s);
      vectors.first->resize(na);
      if (vectors.second) vectors.second->resize(nb);
      for (int i = 0; i < na + nb; ++i)
        (i < na ? (*vectors.first)(i) : (*vectors.second)(i - na)) = (i + 1) * 1e-3;
      int seen = 0;
      for (const Frame& f : enc.encode(s)) {
        SCOPED_TRACE(fmt::format("id 0x{:03X}", f.id));
        ASSERT_TRUE(dbc.count(f.id));
        const Message& msg = dbc.at(f.id);
        EXPECT_EQ(msg.fd, fd);
        EXPECT_EQ(msg.length, f.len);
        EXPECT_EQ(extract(f, msg.signals.at("SEQ")), 0x34u);
        EXPECT_EQ(extract(f, msg.signals.at("AUTH")), 0u);
        const int index = static_cast<int>(f.id - cfg.base_id);
        EXPECT_EQ(msg.signals.count("FLAGS"), fd || index == 0 ? 1u : 0u);
        if (msg.signals.count("FLAGS")) {
          EXPECT_EQ(extract(f, msg.signals.at("FLAGS")), 5u);
        }
        const int first = enc.layout().first_element(index);
        const int count = enc.layout().element_count(index);
        std::size_t elements_here = 0;
        for (const auto& [name, sig] : msg.signals)
          if (name != "SEQ" && name != "AUTH" && name != "FLAGS" && name != "RESERVED")
            ++elements_here;
        EXPECT_EQ(elements_here, static_cast<std::size_t>(count));
        for (int e = first; e < first + count; ++e) {
          const std::string& name = c.names[static_cast<std::size_t>(e)];
          ASSERT_TRUE(msg.signals.count(name)) << name;
          const Signal& sig = msg.signals.at(name);
          EXPECT_EQ(sig.unit, c.units[static_cast<std::size_t>(e)]) << name;
          EXPECT_EQ(sig.is_float, fd) << name;
          ASSERT_LE(static_cast<std::size_t>(sig.start + sig.length),
                    8 * static_cast<std::size_t>(f.len))
              << name;
          const std::uint64_t raw = extract(f, sig);
          if (fd) {
            EXPECT_EQ(std::bit_cast<float>(static_cast<std::uint32_t>(raw)),
                      static_cast<float>((e + 1) * 1e-3))
                << name;
          } else {
            EXPECT_TRUE(sig.is_signed);
            EXPECT_DOUBLE_EQ(static_cast<std::int16_t>(raw) * sig.factor, (e + 1) * 1e-3) << name;
            EXPECT_DOUBLE_EQ(sig.factor, cfg.scale);
          }
          ++seen;
        }
      }
      EXPECT_EQ(seen, na + nb);
    }
  }
}

TEST(CanDbc, TheShippedFileIsWhatNcsDbcWritesForTheBuiltInScenario) {
  EXPECT_EQ(read_shipped_dbc(), scenario_dbc(default_scenario()))
      << "regenerate it: ncs dbc --out msgs/ncs.dbc";
}

TEST(CanDbc, AScenariosDbcFollowsItsIdsScalingFormatAndAttacker) {
  const Scenario s = load_scenario_string(default_scenario_text() + R"(
[attack]
kind = "bias"
position = "mitm"
start_s = 4.0
bias = [0.0, 0.05]

[links.sensor]
transport = "can"
fd = true
id = 0x300

[links.actuation]
transport = "can"
scale = 0.01
)",
                                          "dbc.toml");
  const auto dbc = parse_dbc(scenario_dbc(s));
  // Sensor (FD, one frame) at 0x300 and its upstream block at 0x700 for the gateway;
  // actuation classic at its default block; the estimate is not on CAN.
  ASSERT_EQ(dbc.size(), 3u);
  ASSERT_TRUE(dbc.count(0x300));
  ASSERT_TRUE(dbc.count(0x300 + kUpstreamIdOffset));
  ASSERT_TRUE(dbc.count(0x100));
  EXPECT_EQ(dbc.at(0x300).name, "NCS_SENSOR_0");
  EXPECT_EQ(dbc.at(0x700).name, "NCS_SENSOR_UPSTREAM_0");
  EXPECT_TRUE(dbc.at(0x300).fd);
  EXPECT_EQ(dbc.at(0x300).length, 20);  // 8 + 3 float32, a valid FD length
  EXPECT_TRUE(dbc.at(0x300).signals.at("theta").is_float);
  EXPECT_EQ(dbc.at(0x300).signals.at("F_applied").unit, "N");
  EXPECT_DOUBLE_EQ(dbc.at(0x100).signals.at("F").factor, 0.01);
  EXPECT_NE(scenario_dbc(s).find("BU_: PLANT ESTIMATOR CONTROLLER ATTACKER"), std::string::npos);
}

TEST(CanDbc, UnitsComeFromTheModelsNames) {
  EXPECT_EQ(split_unit("theta [rad]"), (std::pair<std::string, std::string>{"theta", "rad"}));
  EXPECT_EQ(split_unit("thetadot [rad/s]"),
            (std::pair<std::string, std::string>{"thetadot", "rad/s"}));
  EXPECT_EQ(split_unit("u1"), (std::pair<std::string, std::string>{"u1", ""}));
}
