// Writes the seed corpora of the fuzz targets from the project's own encoders, so every seed
// is a real encoding: `make_fuzz_corpus DIR` fills DIR/can_decoder, DIR/lcm_messages,
// DIR/dds_sample, DIR/scenario (the built-in scenario; tests/fuzz/corpus/scenario holds
// more) and DIR/design_bytes (its design as `ncs run` hands it on). tests/fuzz/corpus is
// its output; the fuzz label runs it again into its temporary corpus, so seeds follow
// msgs/ and the codecs when they change.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <ncs/actuation_t.hpp>
#include <ncs/attack_t.hpp>
#include <ncs/control_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <ncs/residual_t.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "can_layouts.hpp"
#include "dds_wire.hpp"
#include "ncs/core/design_codec.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/transport/translators.hpp"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;
using ncs::transport::SampleKind;

void write(const fs::path& dir, const std::string& name, const Bytes& bytes) {
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + (dir / name).string());
}

ncs::Vector ramp(int size, double first, double step) {
  ncs::Vector v(size);
  for (int i = 0; i < size; ++i) v(i) = first + step * i;
  return v;
}

// A sample of `kind` at index k with values a few steps from zero, sized for `a`/`b`.
ncs::transport::LinkSample sample(SampleKind kind, std::uint64_t k, int a, int b,
                                  std::int64_t period_ns) {
  ncs::SampleHeader h;
  h.k = k;
  h.t_ns = static_cast<std::int64_t>(k) * period_ns;
  h.flags = k % 3 == 0 ? ncs::kFlagAlarm : ncs::kFlagNone;
  const double shift = 0.01 * static_cast<double>(k % 7);
  switch (kind) {
    case SampleKind::kSensor:
      return ncs::SensorSample{h, ramp(a, 0.125 + shift, -0.25), ramp(b, 1.5, 0.5)};
    case SampleKind::kEstimate:
      return ncs::EstimateSample{h, ramp(a, -0.5 + shift, 0.125)};
    case SampleKind::kActuation:
      break;
  }
  return ncs::ActuationSample{h, ramp(a, 2.0 + shift, 1.0)};
}

// One frame in the can_decoder input format (fuzz_can_decoder.cpp).
void append_frame(Bytes& out, const ncs::can::Frame& frame, std::uint32_t base_id) {
  static constexpr std::uint8_t kFdLengths[] = {0, 1,  2,  3,  4,  5,  6,  7,
                                                8, 12, 16, 20, 24, 32, 48, 64};
  out.push_back(static_cast<std::uint8_t>(frame.id - base_id + 2));
  std::uint8_t length_code = frame.len;
  if (frame.fd)
    for (std::uint8_t i = 0; i < 16; ++i)
      if (kFdLengths[i] == frame.len) length_code = static_cast<std::uint8_t>(0x80 | i);
  out.push_back(length_code);
  out.insert(out.end(), frame.data.begin(), frame.data.begin() + frame.len);
}

void can_corpus(const fs::path& dir) {
  const auto& links = ncs::fuzz::can_fuzz_links();
  const std::int64_t period_ns = ncs::fuzz::can_fuzz_period_ns();
  for (std::size_t i = 0; i < links.size(); ++i) {
    const auto& layout = links[i].layout;
    ncs::can::Encoder encoder(layout, links[i].key);
    const std::string name = fmt::format("{}_{}_{}_{}x{}", ncs::transport::to_string(layout.kind()),
                                         layout.config().fd ? "fd" : "classic",
                                         ncs::to_string(layout.config().protection),
                                         layout.elements_a(), layout.elements_b());
    // Three samples in a row, and four across SEQ's wrap (k 254..257).
    for (const auto& [first, count, label] :
         {std::tuple{std::uint64_t{0}, 3, "k0"}, std::tuple{std::uint64_t{254}, 4, "wrap"}}) {
      Bytes input = {static_cast<std::uint8_t>(i)};
      for (int j = 0; j < count; ++j) {
        const auto s = sample(layout.kind(), first + static_cast<std::uint64_t>(j),
                              layout.elements_a(), layout.elements_b(), period_ns);
        for (const auto& frame : encoder.encode(s))
          append_frame(input, frame, layout.config().base_id);
      }
      write(dir, fmt::format("{:02}_{}_{}", i, name, label), input);
    }
  }
}

template <class Msg>
Bytes encoded(const Msg& m) {
  Bytes out(static_cast<std::size_t>(m.getEncodedSize()));
  if (m.encode(out.data(), 0, static_cast<int>(out.size())) != static_cast<int>(out.size()))
    throw std::runtime_error("lcm encode failed");
  return out;
}

void lcm_corpus(const fs::path& dir) {
  const ncs::Scenario s = ncs::default_scenario();
  const int n = s.model->n(), m = s.model->m(), p = s.model->p();
  const std::int64_t period_ns = ncs::period_ns_of(s.plant.Ts);
  const std::int64_t sent = 123'456'789;
  using ncs::transport::to_wire;
  write(dir, "sensor",
        encoded(to_wire(
            std::get<ncs::SensorSample>(sample(SampleKind::kSensor, 5, p, m, period_ns)), sent)));
  write(
      dir, "estimate",
      encoded(to_wire(
          std::get<ncs::EstimateSample>(sample(SampleKind::kEstimate, 5, n, 0, period_ns)), sent)));
  write(dir, "actuation",
        encoded(to_wire(
            std::get<ncs::ActuationSample>(sample(SampleKind::kActuation, 5, m, 0, period_ns)),
            sent)));
  ncs::TruthSample truth{{5, 5 * period_ns, ncs::kFlagSaturated},
                         ramp(n, 0.1, 0.1),
                         ramp(m, 1.0, 0.0),
                         ramp(p, -0.2, 0.3)};
  write(dir, "truth", encoded(to_wire(truth, sent)));
  ncs::FilterStep step{{6, 6 * period_ns, 0}, true, ramp(n, 0.0, 0.5), ramp(n, 0.1, 0.5), 0.75};
  write(dir, "filter_step", encoded(to_wire(step, sent)));
  ncs::ResidualReport report{{7, 7 * period_ns, 0},
                             1.25,
                             ramp(p, 0.05, -0.1),
                             {{"chi2", 1.25, 9.21, false}, {"cusum", 0.5, 5.0, true}}};
  write(dir, "residual", encoded(ncs::transport::to_residual(report, sent)));
  ncs::residual_t lost = ncs::transport::to_residual(
      {{8, 8 * period_ns, 0}, std::nan(""), {}, {{"chi2", 0.0, 9.21, false}}}, sent);
  write(dir, "residual_lost_sample", encoded(lost));

  ncs::heartbeat_t hb;
  hb.process = "plant";
  hb.pid = 4242;
  hb.state = ncs::heartbeat_t::RUNNING;
  hb.sent_ns = sent;
  hb.ncounters = 2;
  hb.counter_name = {"samples", "deadline_misses"};
  hb.counter = {1000, 3};
  write(dir, "heartbeat", encoded(hb));
  for (const auto& [command, name] :
       {std::pair{std::int8_t{ncs::control_t::START}, "control_start"},
        std::pair{std::int8_t{ncs::control_t::STOP}, "control_stop"}}) {
    ncs::control_t c;
    c.command = command;
    c.t0_ns = sent;
    c.speed = 1.0;
    write(dir, name, encoded(c));
  }
  ncs::attack_t a;
  a.k = 9;
  a.sent_ns = sent;
  a.link = "sensor";
  a.active = 1;
  a.tampered = 1;
  a.action = ncs::attack_t::SPOOF;
  a.ndelta = static_cast<std::int16_t>(p);
  a.delta.assign(static_cast<std::size_t>(p), 0.5);
  write(dir, "attack", encoded(a));
}

// Fills a sequence with Cyclone's allocator, so freeing the sample frees it.
void fill(dds_sequence_double& seq, const ncs::Vector& v) {
  seq._length = seq._maximum = static_cast<std::uint32_t>(v.size());
  seq._buffer =
      static_cast<double*>(dds_alloc(sizeof(double) * static_cast<std::size_t>(v.size()) + 1));
  seq._release = true;
  for (int i = 0; i < v.size(); ++i) seq._buffer[i] = v(i);
}

void dds_corpus(const fs::path& dir) {
  const ncs::Scenario s = ncs::default_scenario();
  const int n = s.model->n(), m = s.model->m(), p = s.model->p();
  const std::int64_t period_ns = ncs::period_ns_of(s.plant.Ts);
  for (const SampleKind kind :
       {SampleKind::kSensor, SampleKind::kEstimate, SampleKind::kActuation}) {
    ncs::fuzz::DdsSample idl(ncs::fuzz::dds_descriptor(kind));
    const std::int64_t k = 11;
    const auto set_header = [&](auto& msg) {
      msg.k = k;
      msg.t_ns = k * period_ns;
      msg.flags = ncs::kFlagAlarm;
      msg.sent_ns = 987'654'321;
    };
    switch (kind) {
      case SampleKind::kSensor: {
        auto& msg = *static_cast<ncs_dds_SensorSample*>(idl.data);
        set_header(msg);
        fill(msg.y, ramp(p, 0.25, -0.5));
        fill(msg.u_applied, ramp(m, 3.0, 0.0));
        break;
      }
      case SampleKind::kEstimate: {
        auto& msg = *static_cast<ncs_dds_EstimateSample*>(idl.data);
        set_header(msg);
        fill(msg.x_hat, ramp(n, -0.5, 0.25));
        break;
      }
      case SampleKind::kActuation: {
        auto& msg = *static_cast<ncs_dds_ActuationSample*>(idl.data);
        set_header(msg);
        fill(msg.u, ramp(m, 7.5, 0.0));
        break;
      }
    }
    for (const std::uint32_t xcdr : {1u}) {
      Bytes input = {static_cast<std::uint8_t>(kind)};
      const Bytes payload = ncs::fuzz::dds_serialize(idl, xcdr);
      input.insert(input.end(), payload.begin(), payload.end());
      write(dir, fmt::format("{}_xcdr{}", ncs::transport::to_string(kind), xcdr), input);
    }
  }
}

// The built-in scenario's design as `ncs run` hands it to its processes.
void design_corpus(const fs::path& dir) {
  const std::string& text = ncs::default_scenario_text();
  const ncs::Scenario s = ncs::default_scenario();
  const std::string bytes = ncs::encode_design(ncs::design_system(s), text, s.seed);
  write(dir, "builtin_cart_pole.design", Bytes(bytes.begin(), bytes.end()));
}

void scenario_corpus(const fs::path& dir) {
  const std::string& text = ncs::default_scenario_text();
  write(dir, "builtin_cart_pole.toml", Bytes(text.begin(), text.end()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    fmt::print(stderr, "usage: make_fuzz_corpus DIR\n");
    return 2;
  }
  try {
    const fs::path out(argv[1]);
    can_corpus(out / "can_decoder");
    lcm_corpus(out / "lcm_messages");
    dds_corpus(out / "dds_sample");
    scenario_corpus(out / "scenario");
    design_corpus(out / "design_bytes");
    fmt::print("make_fuzz_corpus: seeds written under {}\n", out.string());
  } catch (const std::exception& e) {
    fmt::print(stderr, "make_fuzz_corpus: {}\n", e.what());
    return 1;
  }
  return 0;
}
