// forge_control URL ATTACK COUNT [PROCESS]: plays one attack on the control plane of a run,
// from inside its network namespace, as any process there could:
//   stop            COUNT unsigned control_t STOP
//   stop-wrong-key  COUNT STOP with a well-formed trailer as "launcher" under a random key
//   done            COUNT unsigned heartbeat DONE claiming to be PROCESS
//   counters        COUNT unsigned heartbeat RUNNING from PROCESS with absurd counters
//   truth           COUNT well-formed truth_t (shape copied from a genuine one) for samples
//                   2 s ahead of the plant, with states of 1e6, signed under a random key
//   residual        COUNT unsigned residual_t 2 s ahead of the estimator, every detector in alarm
//   replay          the first genuine NCS_HEARTBEAT datagram heard, sent again COUNT times
//   flood           COUNT datagrams over the control channels: garbage, unsigned, bad tags
// and on the loop's own links (no authentication there: they are the attack surface),
// each a genuine datagram copied and altered:
//   future-sensor   COUNT sensor samples with k = 2^40 + i (ahead of every receiver's clock)
//   future-estimate COUNT estimates with k = 2^40 + i
//   future-actuation COUNT commands with k = 2^62 + i
//   short-sensor    COUNT sensor samples whose output count is -32768
//   negative-string COUNT 47-byte heartbeats whose process-name length is INT32_MIN
// It listens on the channels it forges on and prints one line, "seen S decoded D": S of its
// datagrams came back over the bus and D of those decode with lcm-gen's own decoder, i.e.
// a receiver that does not authenticate would take them. Exit 0 when all were sent.
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <ncs/actuation_t.hpp>
#include <ncs/control_t.hpp>
#include <ncs/estimate_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <ncs/residual_t.hpp>
#include <ncs/sensor_t.hpp>
#include <ncs/truth_t.hpp>
#include <memory>
#include <optional>
#include <poll.h>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ncs/transport/control_auth.hpp"
#include "ncs/transport/lcm_bus.hpp"  // lcm_channel_url: which port each channel is on

namespace {

using Bytes = std::vector<std::uint8_t>;
using Clock = std::chrono::steady_clock;

template <class Msg>
Bytes encode(const Msg& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

// A trailer that has the right form and claims `sender`, under a key nobody in the run has.
Bytes sign_with_random_key(const std::string& channel, const Bytes& body,
                           const std::string& sender) {
  ncs::transport::ControlAuthenticator forger(
      sender, ncs::transport::ControlKeys::from_run_key(ncs::transport::random_run_key()));
  Bytes out;
  forger.seal(channel, body, out);
  return out;
}

// `v` big-endian at `offset`, as LCM encodes integers.
template <class Int>
void put_be(Bytes& b, std::size_t offset, Int v) {
  for (std::size_t i = 0; i < sizeof(Int); ++i)
    b[offset + i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * (sizeof(Int) - 1 - i)));
}

// Everything heard on the channels we forge on, and the first genuine datagram of each.
struct Ears {
  std::set<Bytes> ours;  // what we sent, to recognise it coming back
  std::size_t seen = 0, decoded = 0;
  std::map<std::string, Bytes> first_heard;
  std::function<bool(const std::string&, const Bytes&)> decodes;

  void on(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    const auto* p = static_cast<const std::uint8_t*>(rbuf->data);
    Bytes got(p, p + rbuf->data_size);
    if (ours.count(got) != 0) {
      ++seen;
      if (decodes(channel, got)) ++decoded;
      return;
    }
    first_heard.emplace(channel, std::move(got));
  }
};

// lcm-gen's decoder, which reads the body and ignores what follows it (a trailer).
template <class Msg>
bool stock_decodes(const Bytes& b) {
  Msg m;
  return m.decode(b.data(), 0, static_cast<int>(b.size())) > 0;
}

bool decodes_on(const std::string& channel, const Bytes& b) {
  if (channel == "NCS_CONTROL") return stock_decodes<ncs::control_t>(b);
  if (channel == "NCS_HEARTBEAT") return stock_decodes<ncs::heartbeat_t>(b);
  if (channel == "NCS_TRUTH") return stock_decodes<ncs::truth_t>(b);
  if (channel == "NCS_RESIDUAL") return stock_decodes<ncs::residual_t>(b);
  if (channel == "NCS_SENSOR") return stock_decodes<ncs::sensor_t>(b);
  if (channel == "NCS_ESTIMATE") return stock_decodes<ncs::estimate_t>(b);
  if (channel == "NCS_ACTUATION") return stock_decodes<ncs::actuation_t>(b);
  return false;
}

// The run's bus as a forger sees it: one LCM instance per channel, on that channel's port.
class Wire {
 public:
  explicit Wire(std::string url) : url_(std::move(url)) {}
  // Nullptr when LCM cannot open the channel's URL.
  lcm::LCM* on(const std::string& channel) {
    const std::string url = ncs::transport::lcm_channel_url(url_, channel);
    auto& slot = by_url_[url];
    if (!slot) {
      slot = std::make_unique<lcm::LCM>(url);
      if (!slot->good()) return nullptr;
    }
    return slot.get();
  }
  // Handles what arrives within `timeout_ms` on any instance; returns how many it handled.
  int pump(int timeout_ms) {
    std::vector<pollfd> fds;
    std::vector<lcm::LCM*> owners;
    for (auto& [url, l] : by_url_) {
      fds.push_back({l->getFileno(), POLLIN, 0});
      owners.push_back(l.get());
    }
    if (::poll(fds.data(), fds.size(), timeout_ms) <= 0) return 0;
    int handled = 0;
    for (std::size_t i = 0; i < fds.size(); ++i)
      if (fds[i].revents & POLLIN) handled += owners[i]->handleTimeout(0) > 0 ? 1 : 0;
    return handled;
  }

 private:
  std::string url_;
  std::map<std::string, std::unique_ptr<lcm::LCM>> by_url_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: forge_control URL ATTACK COUNT [PROCESS]\n";
    return 2;
  }
  const std::string url = argv[1], attack = argv[2];
  const int count = std::atoi(argv[3]);
  const std::string process = argc > 4 ? argv[4] : "plant";
  Wire bus(url);
  Ears ears;
  ears.decodes = decodes_on;
  // lcm-gen's own decoder would allocate 2 GiB and read past these (the fuzz regressions):
  // none of them is a message, so none counts as decoded.
  if (attack == "short-sensor" || attack == "negative-string")
    ears.decodes = [](const std::string&, const Bytes&) { return false; };
  for (const char* ch : {"NCS_CONTROL", "NCS_HEARTBEAT", "NCS_TRUTH", "NCS_RESIDUAL",
                         "NCS_SENSOR", "NCS_ESTIMATE", "NCS_ACTUATION"}) {
    lcm::LCM* lcm = bus.on(ch);
    if (lcm == nullptr) {
      std::cerr << "forge_control: LCM unavailable at " << url << " for " << ch << '\n';
      return 1;
    }
    lcm::Subscription* sub = lcm->subscribe(ch, &Ears::on, &ears);
    if (sub == nullptr) return 1;
    sub->setQueueCapacity(100'000);  // LCM drops silently past 30 queued by default
  }
  // Hear what is on the bus until `enough()` or for at most `seconds`.
  const auto pump_until = [&](double seconds, const auto& enough) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (!enough() && Clock::now() < end) bus.pump(10);
  };
  const auto first = [&](const std::string& channel) -> std::optional<Bytes> {
    for (int i = 0; i < 500 && !ears.first_heard.count(channel); ++i) bus.pump(10);
    const auto it = ears.first_heard.find(channel);
    if (it == ears.first_heard.end()) return std::nullopt;
    return it->second;
  };
  std::vector<std::pair<std::string, Bytes>> plan;  // channel, datagram

  if (attack == "stop" || attack == "stop-wrong-key") {
    ncs::control_t stop{};
    stop.command = ncs::control_t::STOP;
    const Bytes body = encode(stop);
    for (int i = 0; i < count; ++i)
      plan.emplace_back("NCS_CONTROL", attack == "stop"
                                           ? body
                                           : sign_with_random_key("NCS_CONTROL", body, "launcher"));
  } else if (attack == "done" || attack == "counters") {
    ncs::heartbeat_t hb{};
    hb.process = process;
    hb.pid = 1;
    if (attack == "done") {
      hb.state = ncs::heartbeat_t::DONE;
    } else {
      hb.state = ncs::heartbeat_t::RUNNING;
      hb.counter_name = {"samples", "link.sensor.sent", "link.sensor.delivered", "deadline_misses"};
      hb.counter = {999'999, 999'999, 1, 424'242};
    }
    hb.ncounters = static_cast<std::int16_t>(hb.counter.size());
    for (int i = 0; i < count; ++i) {
      hb.sent_ns = i;
      plan.emplace_back("NCS_HEARTBEAT", encode(hb));
    }
  } else if (attack == "truth" || attack == "residual") {
    const std::string channel = attack == "truth" ? "NCS_TRUTH" : "NCS_RESIDUAL";
    const auto genuine = first(channel);
    if (!genuine) {
      std::cerr << "forge_control: heard no " << channel << " to copy the shape of\n";
      return 1;
    }
    if (attack == "truth") {
      ncs::truth_t t;
      if (t.decode(genuine->data(), 0, static_cast<int>(genuine->size())) <= 0) return 1;
      const std::int64_t ahead = t.k + 200;  // 2 s ahead: before the plant's own truth
      for (int i = 0; i < count; ++i) {
        t.k = ahead + i;
        t.t_ns = t.k * 10'000'000;
        for (auto& x : t.x) x = 1e6;  // a runaway the scorer would call unstable
        plan.emplace_back(channel, sign_with_random_key(channel, encode(t), "plant"));
      }
    } else {
      ncs::residual_t r;
      if (r.decode(genuine->data(), 0, static_cast<int>(genuine->size())) <= 0) return 1;
      const std::int64_t ahead = r.k + 200;
      for (int i = 0; i < count; ++i) {
        r.k = ahead + i;
        r.t_ns = r.k * 10'000'000;
        r.z = 1e6;
        for (std::size_t d = 0; d < r.alarm.size(); ++d) {
          r.alarm[d] = true;
          r.statistic[d] = 1e6;
        }
        plan.emplace_back(channel, encode(r));
      }
    }
  } else if (attack == "replay") {
    const auto genuine = first("NCS_HEARTBEAT");
    if (!genuine) {
      std::cerr << "forge_control: heard no heartbeat to replay\n";
      return 1;
    }
    for (int i = 0; i < count; ++i) plan.emplace_back("NCS_HEARTBEAT", *genuine);
  } else if (attack == "flood") {
    std::mt19937 rng(7);
    ncs::control_t stop{};
    stop.command = ncs::control_t::STOP;
    ncs::heartbeat_t done{};
    done.process = process;
    done.state = ncs::heartbeat_t::DONE;
    const Bytes forged_stop = sign_with_random_key("NCS_CONTROL", encode(stop), "launcher");
    for (int i = 0; i < count; ++i) {
      switch (i % 4) {
        case 0: {
          Bytes junk(1 + rng() % 300);
          for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
          plan.emplace_back(i % 8 == 0 ? "NCS_TRUTH" : "NCS_HEARTBEAT", std::move(junk));
          break;
        }
        case 1:
          plan.emplace_back("NCS_CONTROL", encode(stop));
          break;
        case 2:
          plan.emplace_back("NCS_CONTROL", forged_stop);
          break;
        default:
          plan.emplace_back("NCS_HEARTBEAT", encode(done));
          break;
      }
    }
  } else if (attack.rfind("future-", 0) == 0 || attack == "short-sensor") {
    // LCM body: 8-byte fingerprint, then k (int64) first in every loop message; in
    // sensor_t the output count (int16) follows k, t_ns, sent_ns and flags, at byte 36.
    const std::string link = attack == "short-sensor" ? "sensor" : attack.substr(7);
    std::string channel = "NCS_";
    for (const char c : link) channel += static_cast<char>(std::toupper(c));
    const auto genuine = first(channel);
    if (!genuine || genuine->size() < 38) {
      std::cerr << "forge_control: heard no " << channel << " to copy\n";
      return 1;
    }
    const std::int64_t base = link == "actuation" ? (std::int64_t{1} << 62) : (std::int64_t{1} << 40);
    for (int i = 0; i < count; ++i) {
      Bytes b = *genuine;
      if (attack == "short-sensor")
        put_be<std::int16_t>(b, 36, std::numeric_limits<std::int16_t>::min());
      else
        put_be<std::int64_t>(b, 8, base + i);
      plan.emplace_back(channel, std::move(b));
    }
  } else if (attack == "negative-string") {
    // The datagram that crashed the launcher before decoding was bounded: a heartbeat's
    // fingerprint, then the process name's length INT32_MIN, then 35 bytes of nothing.
    const Bytes body = encode(ncs::heartbeat_t{});
    for (int i = 0; i < count; ++i) {
      Bytes b(47, 0);
      std::copy(body.begin(), body.begin() + 8, b.begin());
      put_be<std::int32_t>(b, 8, std::numeric_limits<std::int32_t>::min());
      b[46] = static_cast<std::uint8_t>(i);  // distinct, so each is recognised coming back
      plan.emplace_back("NCS_HEARTBEAT", std::move(b));
    }
  } else {
    std::cerr << "forge_control: unknown attack '" << attack << "'\n";
    return 2;
  }

  for (const auto& entry : plan) ears.ours.insert(entry.second);
  const bool flood = attack == "flood";
  for (const auto& [channel, bytes] : plan) {
    lcm::LCM* lcm = bus.on(channel);
    if (lcm == nullptr || lcm->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size())) != 0)
      return 1;
    // A flood at a rate the receivers' sockets absorb; the rest at a sender's own pace.
    std::this_thread::sleep_for(flood ? std::chrono::microseconds(250)
                                      : std::chrono::microseconds(20'000));
    while (bus.pump(0) > 0) {
    }
  }
  // Every datagram sent comes back over the bus (they are counted per copy, so repeats
  // count): wait for all of them rather than a fixed while, up to 3 s on a loaded host.
  pump_until(3.0, [&] { return ears.seen >= plan.size(); });
  std::cout << "seen " << ears.seen << " decoded " << ears.decoded << '\n';
  return 0;
}
