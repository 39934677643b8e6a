// msgs/ncs.dbc describes what the codec puts on the wire: every message and signal of the
// default id blocks is checked against frames the Encoder really produces.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <bit>
#include <fstream>
#include <map>
#include <regex>
#include <string>

#include "ncs/can/codec.hpp"

using namespace ncs;
using namespace ncs::can;
using transport::SampleKind;
using transport::SampleShape;

namespace {

struct Signal {
  int start = 0, length = 0;
  bool little_endian = true, is_signed = false, is_float = false;
  double factor = 1.0;
};
struct Message {
  std::string name;
  int length = 0;
  bool fd = false;
  std::map<std::string, Signal> signals;
};

std::map<std::uint32_t, Message> load_dbc() {
  std::ifstream in(std::string(NCS_SOURCE_DIR) + "/msgs/ncs.dbc");
  EXPECT_TRUE(in) << "msgs/ncs.dbc missing";
  const std::regex bo(R"(^BO_ (\d+) (\w+): (\d+) \w+)");
  const std::regex sg(R"(^ SG_ (\w+) : (\d+)\|(\d+)@([01])([+-]) \(([-0-9.eE+]+),([-0-9.eE+]+)\))");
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
      out[current].signals[m[1]] = Signal{std::stoi(m[2]), std::stoi(m[3]), m[4] == "1",
                                          m[5] == "-",     false,           std::stod(m[6])};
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
};

}  // namespace

TEST(CanDbc, EveryFrameAndSignalMatchesTheEncoder) {
  const auto dbc = load_dbc();
  ASSERT_EQ(dbc.size(), 96u);
  for (const Case c :
       {Case{SampleKind::kActuation, 0x100, 0x180}, Case{SampleKind::kSensor, 0x110, 0x190},
        Case{SampleKind::kEstimate, 0x120, 0x1A0}}) {
    for (const bool fd : {false, true}) {
      const int elements = fd ? 16 * kFdElementsPerFrame : 31;  // all 16 ids in use
      const SampleShape shape = c.kind == SampleKind::kSensor ? SampleShape{1, elements - 20, 20}
                                                              : SampleShape{elements, elements, 1};
      CanLinkConfig cfg;
      cfg.fd = fd;
      cfg.base_id = fd ? c.fd_base : c.classic_base;
      Encoder enc(LinkLayout(cfg, c.kind, shape), std::nullopt);
      ASSERT_EQ(enc.layout().frames(), 16);
      transport::WireSample s;
      s.header.k = 0x1234;
      s.header.flags = 0x5;
      const int na = enc.layout().elements_a(), nb = enc.layout().elements_b();
      s.a.resize(na);
      s.b.resize(nb);
      for (int i = 0; i < na + nb; ++i) (i < na ? s.a(i) : s.b(i - na)) = (i + 1) * 1e-3;
      const auto frames = enc.encode(s);
      for (const Frame& f : frames) {
        SCOPED_TRACE(fmt::format("id 0x{:03X}", f.id));
        ASSERT_TRUE(dbc.count(f.id));
        const Message& msg = dbc.at(f.id);
        EXPECT_EQ(msg.fd, fd);
        EXPECT_EQ(msg.length, fd ? 64 : 8);
        EXPECT_LE(f.len, msg.length);
        EXPECT_EQ(extract(f, msg.signals.at("SEQ")), 0x34u);
        EXPECT_EQ(extract(f, msg.signals.at("AUTH")), 0u);
        const int index = static_cast<int>(f.id - cfg.base_id);
        EXPECT_EQ(msg.signals.count("FLAGS"), fd || index == 0 ? 1u : 0u);
        if (msg.signals.count("FLAGS")) {
          EXPECT_EQ(extract(f, msg.signals.at("FLAGS")), 5u);
        }
        int seen = 0;
        for (const auto& [name, sig] : msg.signals) {
          if (name[0] != 'E') continue;
          const int e = std::stoi(name.substr(1));
          EXPECT_EQ(sig.is_float, fd) << name;
          const std::uint64_t raw = extract(f, sig);
          if (8 * static_cast<std::size_t>(f.len) <
              static_cast<std::size_t>(sig.start + sig.length))
            continue;
          ++seen;
          if (fd) {
            EXPECT_EQ(std::bit_cast<float>(static_cast<std::uint32_t>(raw)),
                      static_cast<float>((e + 1) * 1e-3))
                << name;
          } else {
            EXPECT_TRUE(sig.is_signed);
            EXPECT_DOUBLE_EQ(static_cast<std::int16_t>(raw) * sig.factor, (e + 1) * 1e-3) << name;
            EXPECT_DOUBLE_EQ(sig.factor, cfg.scale);
          }
        }
        EXPECT_EQ(seen, enc.layout().element_count(index));
      }
    }
  }
}
