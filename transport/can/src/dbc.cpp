// write_dbc: the same layout as the codec (LinkLayout decides frames, lengths and element
// slots), so the file cannot drift from what is on the wire; test_can_dbc checks it against
// the Encoder.
#include "ncs/can/dbc.hpp"

#include <fmt/format.h>

#include <cctype>
#include <set>
#include <stdexcept>

#include "ncs/can/can_sample_channel.hpp"
#include "ncs/can/codec.hpp"

namespace ncs::can {

using transport::SampleKind;

std::pair<std::string, std::string> split_unit(const std::string& model_name) {
  const auto open = model_name.find('[');
  const auto close = model_name.rfind(']');
  if (open == std::string::npos || close == std::string::npos || close < open)
    return {model_name, ""};
  std::string name = model_name.substr(0, open);
  while (!name.empty() && name.back() == ' ') name.pop_back();
  return {name, model_name.substr(open + 1, close - open - 1)};
}

namespace {

// A DBC identifier (C-like) from a model name.
std::string identifier(const std::string& text) {
  std::string out;
  for (const char c : text) out += std::isalnum(static_cast<unsigned char>(c)) != 0 ? c : '_';
  if (out.empty() || std::isdigit(static_cast<unsigned char>(out.front())) != 0) out = "S" + out;
  return out;
}

struct Element {
  std::string signal;   // DBC name, "theta"
  std::string unit;     // "rad"
  std::string comment;  // what it is, with the model's full name
};

// The elements of one link (a then b), named uniquely and apart from the header signals.
std::vector<Element> elements_of(const DbcLink& link) {
  std::set<std::string> taken{"SEQ", "AUTH", "FLAGS", "RESERVED"};
  std::vector<Element> out;
  const auto add = [&](const std::string& model_name, bool b) {
    const auto [name, unit] = split_unit(model_name);
    Element e;
    e.signal = identifier(name);
    switch (link.kind) {
      case SampleKind::kSensor:
        if (b) e.signal += "_applied";
        e.comment = b ? fmt::format("input {} as the plant applied it", model_name)
                      : fmt::format("measured output {}", model_name);
        break;
      case SampleKind::kEstimate:
        e.signal += "_hat";
        e.comment = fmt::format("estimate of state {}", model_name);
        break;
      case SampleKind::kActuation:
        e.comment = fmt::format("commanded input {}", model_name);
        break;
    }
    if (taken.count(e.signal) != 0) e.signal += fmt::format("_{}", out.size());
    taken.insert(e.signal);
    e.unit = unit;
    out.push_back(std::move(e));
  };
  for (const auto& n : link.elements_a) add(n, false);
  for (const auto& n : link.elements_b) add(n, true);
  return out;
}

// A shape whose sizes give LinkLayout this link's element counts.
transport::SampleShape shape_of(const DbcLink& link) {
  const int a = static_cast<int>(link.elements_a.size());
  const int b = static_cast<int>(link.elements_b.size());
  switch (link.kind) {
    case SampleKind::kSensor:
      return {0, b, a};
    case SampleKind::kEstimate:
      return {a, 0, 0};
    case SampleKind::kActuation:
      return {0, a, 0};
  }
  return {};
}

struct LinkRole {
  const LinkConfig* link;
  SampleKind kind;
  const char* name;
  const char* sender;
  const char* receiver;
  std::uint32_t default_block;  // the ids scenario.cpp gives a CAN link without `id`
};

}  // namespace

std::vector<DbcLink> dbc_links(const Scenario& s) {
  if (!s.model) throw std::invalid_argument("dbc: the scenario has no model");
  const LinkRole roles[] = {
      {&s.links.actuation, SampleKind::kActuation, "ACTUATION", "CONTROLLER", "PLANT", 0x100},
      {&s.links.sensor, SampleKind::kSensor, "SENSOR", "PLANT", "ESTIMATOR", 0x110},
      {&s.links.estimate, SampleKind::kEstimate, "ESTIMATE", "ESTIMATOR", "CONTROLLER", 0x120},
  };
  bool any_can = false;
  for (const LinkRole& r : roles) any_can = any_can || r.link->transport == "can";
  std::vector<DbcLink> out;
  for (const LinkRole& r : roles) {
    const auto add = [&](std::string name, const CanLinkConfig& config, const char* receiver) {
      DbcLink l;
      l.name = std::move(name);
      l.kind = r.kind;
      l.config = config;
      switch (r.kind) {
        case SampleKind::kSensor:
          l.elements_a = s.model->output_names();
          l.elements_b = s.model->input_names();
          break;
        case SampleKind::kEstimate:
          l.elements_a = s.model->state_names();
          break;
        case SampleKind::kActuation:
          l.elements_a = s.model->input_names();
          break;
      }
      l.sender = r.sender;
      l.receiver = receiver;
      out.push_back(std::move(l));
    };
    if (!any_can) {
      for (const bool fd : {false, true}) {
        CanLinkConfig config;
        config.fd = fd;
        config.base_id = r.default_block + (fd ? 0x80u : 0u);
        config.data_id = config.base_id;
        add(fd ? std::string(r.name) + "_FD" : r.name, config, r.receiver);
      }
      continue;
    }
    if (r.link->transport != "can") continue;
    add(r.name, r.link->can, r.receiver);
    // A gateway on the link: the sender transmits on the upstream block, the attacker forwards.
    const bool intercepted = s.attack && !s.attack->spoofs() &&
                             ((r.kind == SampleKind::kSensor && s.attack->on_sensor_link()) ||
                              (r.kind == SampleKind::kActuation && s.attack->on_actuation_link()));
    if (intercepted) {
      CanLinkConfig upstream = r.link->can;
      upstream.base_id += kUpstreamIdOffset;
      add(std::string(r.name) + "_UPSTREAM", upstream, "ATTACKER");
    }
  }
  return out;
}

std::string write_dbc(const std::vector<DbcLink>& links, const std::string& title) {
  std::set<std::string> extra_nodes;
  std::string messages, comments, values, valtypes, formats;
  const auto line = [](std::string& to, const std::string& text) {
    to += text;
    to += '\n';
  };
  for (const DbcLink& link : links) {
    for (const std::string& node : {link.sender, link.receiver})
      if (node != "PLANT" && node != "ESTIMATOR" && node != "CONTROLLER") extra_nodes.insert(node);
    const LinkLayout layout(link.config, link.kind, shape_of(link));
    const std::vector<Element> elements = elements_of(link);
    const bool fd = link.config.fd;
    const double scale = link.config.scale;
    const std::string& rx = link.receiver;
    for (int f = 0; f < layout.frames(); ++f) {
      const std::uint32_t id = layout.id(f);
      line(messages, fmt::format("BO_ {} NCS_{}_{}: {} {}", id, link.name, f,
                                 static_cast<int>(layout.length(f)), link.sender));
      line(messages, fmt::format(R"( SG_ SEQ : 0|8@1+ (1,0) [0|255] "" {})", rx));
      line(messages, fmt::format(R"( SG_ AUTH : 15|24@0+ (1,0) [0|16777215] "" {})", rx));
      line(comments, fmt::format(R"(CM_ SG_ {} SEQ "Sample index k mod 256; the E2E alive )"
                                 R"(counter and the SecOC truncated freshness value";)",
                                 id));
      line(comments, fmt::format(R"(CM_ SG_ {} AUTH "protection none: 0; e2e: CRC-8 SAE J1850 )"
                                 R"(in the first byte, then 0; secoc: 24-bit truncated )"
                                 R"(AES-128-CMAC";)",
                                 id));
      if (fd || f == 0) {
        line(messages, fmt::format(R"( SG_ FLAGS : 32|16@1+ (1,0) [0|65535] "" {})", rx));
        line(comments, fmt::format(R"(CM_ SG_ {} FLAGS "SampleFlags: bit 0 saturated, bit 1 )"
                                   R"(safe input, bit 2 alarm";)",
                                   id));
      }
      if (fd) line(messages, fmt::format(R"( SG_ RESERVED : 48|16@1+ (1,0) [0|0] "" {})", rx));
      std::vector<std::string> carried;
      const int first = layout.first_element(f);
      for (int j = 0; j < layout.element_count(f); ++j) {
        const Element& e = elements[static_cast<std::size_t>(first + j)];
        carried.push_back(e.signal);
        if (fd) {
          line(messages, fmt::format(R"( SG_ {} : {}|32@1- (1,0) [-3.4E+38|3.4E+38] "{}" {})",
                                     e.signal, 64 + 32 * j, e.unit, rx));
          line(valtypes, fmt::format("SIG_VALTYPE_ {} {} : 1;", id, e.signal));
        } else {
          // Frame 0 carries one element after FLAGS; the others two, at bits 32 and 48.
          const int start = f == 0 ? 48 : 32 + 16 * j;
          line(messages, fmt::format(R"( SG_ {} : {}|16@1- ({:g},0) [{:g}|{:g}] "{}" {})", e.signal,
                                     start, scale, -32767 * scale, 32767 * scale, e.unit, rx));
          line(values, fmt::format(R"(VAL_ {} {} -32768 "NaN" ;)", id, e.signal));
        }
        line(comments, fmt::format(R"(CM_ SG_ {} {} "{}";)", id, e.signal, e.comment));
      }
      line(messages, "");
      line(comments,
           fmt::format(
               R"(CM_ BO_ {} "{} link, {} frame {}: {}{}";)", id, link.name,
               fd ? "CAN FD" : "classic", f, fmt::join(carried, ", "),
               fd ? ", float32"
                  : fmt::format(", int16 x {:g}, -32768 = NaN, saturated at +-32767", scale)));
      if (fd) line(formats, fmt::format(R"(BA_ "VFrameFormat" BO_ {} 14;)", id));
    }
  }
  std::string out;
  line(out, R"(VERSION "ncs-testbed 2")");
  line(out, "");
  line(out, "NS_ :");
  for (const char* ns : {"CM_", "BA_DEF_", "BA_", "VAL_", "BA_DEF_DEF_", "SIG_VALTYPE_"})
    line(out, fmt::format("\t{}", ns));
  line(out, "");
  line(out, "BS_:");
  line(out, "");
  std::string nodes = "BU_: PLANT ESTIMATOR CONTROLLER";
  for (const auto& n : extra_nodes) nodes += " " + n;
  line(out, nodes);
  line(out, "");
  out += messages;
  line(out, fmt::format(R"(CM_ "{}";)", title));
  out += comments;
  line(out, R"(BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG",)"
            R"("reserved","reserved","reserved","reserved","reserved","reserved","reserved",)"
            R"("reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";)");
  line(out, R"(BA_DEF_DEF_ "VFrameFormat" "StandardCAN";)");
  out += formats;
  out += values;
  out += valtypes;
  return out;
}

std::string scenario_dbc(const Scenario& s) {
  return write_dbc(
      dbc_links(s),
      fmt::format("ncs-testbed loop links over CAN (docs/can.md), written by `ncs dbc` "
                  "for scenario {} (model {}): its ids, scaling and frame formats",
                  s.name, s.model->kind()));
}

}  // namespace ncs::can
