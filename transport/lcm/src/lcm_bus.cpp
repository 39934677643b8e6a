// LcmBus: one LCM instance per channel port, raw subscriptions with own decoding, counters,
// event-loop hookup.
#include "ncs/transport/lcm_bus.hpp"

#include <fmt/format.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <utility>

#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/protocol.hpp"

namespace ncs::transport {

namespace {

constexpr std::string_view kUdpm = "udpm://";
constexpr int kDefaultUdpmPort = 7667;  // LCM's, when a udpm URL names none
constexpr int kLinkPorts = 32;
constexpr std::int64_t kFenceResendNs = 20'000'000;

// The run protocol's channels: fixed, so that they never share a port with a link.
constexpr std::array<const char*, 6> kProtocolChannels = {kControlChannel,    kHeartbeatChannel,
                                                          kTruthChannel,      kResidualChannel,
                                                          kFilterStepChannel, kAttackChannel};

std::uint32_t fnv1a(std::string_view s) {
  std::uint32_t h = 2166136261u;
  for (const char c : s) h = (h ^ static_cast<unsigned char>(c)) * 16777619u;
  return h;
}

}  // namespace

int lcm_port_offset(std::string_view channel) {
  for (std::size_t i = 0; i < kProtocolChannels.size(); ++i)
    if (channel == kProtocolChannels[i]) return static_cast<int>(i) + 1;
  const int first = static_cast<int>(kProtocolChannels.size()) + 1;
  static_assert(kProtocolChannels.size() + kLinkPorts == kLcmPortSpan);
  return first + static_cast<int>(fnv1a(channel) % kLinkPorts);
}

namespace {

bool is_udpm(const std::string& url) { return url.compare(0, kUdpm.size(), kUdpm) == 0; }

// `url` with its port moved up by `offset` (udpm only).
std::string port_url(const std::string& url, int offset) {
  if (!is_udpm(url)) return url;  // memq, file: no ports
  // udpm://GROUP[:PORT][?OPTIONS]
  const std::size_t query = url.find('?', kUdpm.size());
  const std::string_view address = std::string_view(url).substr(
      kUdpm.size(), query == std::string::npos ? std::string::npos : query - kUdpm.size());
  const std::size_t colon = address.rfind(':');
  const std::string_view group = address.substr(0, colon);
  int port = kDefaultUdpmPort;
  if (colon != std::string_view::npos) {
    const std::string_view digits = address.substr(colon + 1);
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), port);
    if (ec != std::errc{} || end != digits.data() + digits.size() || port < 1)
      throw std::invalid_argument(
          fmt::format("LCM URL '{}': port '{}' is not a port number", url, digits));
  }
  if (port > 65535 - kLcmPortSpan)
    throw std::invalid_argument(fmt::format(
        "LCM URL '{}': port {} leaves no room for the {} channel ports above it (at most {})", url,
        port, kLcmPortSpan, 65535 - kLcmPortSpan));
  const std::string options = query == std::string::npos ? "" : url.substr(query);
  return fmt::format("{}{}:{}{}", kUdpm, group.empty() ? "239.255.76.67" : group, port + offset,
                     options);
}

}  // namespace

std::string lcm_channel_url(const std::string& url, std::string_view channel) {
  return port_url(url, lcm_port_offset(channel));
}

LcmBus::LcmBus(const std::string& url) : url_(url) {
  // Now, so a bad URL or a missing multicast route fails here, not at a first sample, and
  // no protocol message of a run is the first on its port.
  for (const char* channel : kProtocolChannels) open_for_publishing(channel);
}

LcmBus::~LcmBus() { detach(); }

LcmBus::Port& LcmBus::open_port(const std::string& url) {
  const auto [it, added] = ports_.try_emplace(url);
  Port& port = it->second;
  if (!added) return port;
  port.url = url;
  port.lcm = std::make_unique<lcm::LCM>(url);
  if (!port.lcm->good()) {
    ports_.erase(it);
    throw std::runtime_error(fmt::format(
        "LCM: cannot open '{}' (for udpm on one host, lo needs multicast and a route for "
        "224.0.0.0/4; see ncs::transport::enter_private_network_namespace)",
        url));
  }
  if (!every_channel_.empty()) start_receiving(port);
  return port;
}

LcmBus::Port& LcmBus::port_of(const std::string& channel) {
  const auto it = channel_port_.find(channel);
  if (it != channel_port_.end()) return *it->second;
  Port& port = open_port(lcm_channel_url(url_, channel));
  channel_port_.emplace(channel, &port);
  return port;
}

void LcmBus::start_receiving(Port& port) {
  if (port.receiving) return;
  for (const auto& every : every_channel_) subscribe_every_channel_on(port, every);
  const int fd = port.lcm->getFileno();  // starts LCM's receive thread
  if (fd < 0) throw std::runtime_error(fmt::format("LCM: cannot receive on '{}'", port.url));
  port.receiving = true;
  if (loop_ != nullptr) loop_->add_reader(fd, [this, &port] { handle_ready(port); });
}

void LcmBus::subscribe_every_channel_on(Port& port, const EveryChannel& every) {
  lcm::Subscription* s = port.lcm->subscribeFunction(".*", every.handler, every.user);
  if (s == nullptr)
    throw std::runtime_error(
        fmt::format("LCM: cannot subscribe to every channel on '{}'", port.url));
  s->setQueueCapacity(every.queue_capacity);
}

void LcmBus::handle_ready(Port& port) {
  Port* const outer = std::exchange(dispatching_, &port);
  const int rc = port.lcm->handleTimeout(0);
  dispatching_ = outer;
  if (handler_error_) std::rethrow_exception(std::exchange(handler_error_, nullptr));
  if (rc < 0) throw std::runtime_error(fmt::format("LCM: handle failed on '{}'", port.url));
}

bool LcmBus::handle_all_sent_before_now(std::int64_t timeout_ns) {
  const std::string fence = fmt::format("NCS_FENCE_{}", ::getpid());
  // Unguessable, and the only value that counts: the pid is in every heartbeat, so a
  // forger on the bus could otherwise send a fence ahead of ours and cut the drain short.
  std::random_device entropy;
  const std::uint64_t nonce = (std::uint64_t{entropy()} << 32) | entropy();
  const std::int64_t deadline = monotonic_ns() + timeout_ns;
  ChannelCounters& counters = counters_[fence];
  bool all_back = true;
  for (auto& [url, port] : ports_) {
    if (!port.receiving || &port == dispatching_) continue;
    if (!port.fence_subscribed) {
      port.fence_counters = &counters;
      lcm::Subscription* s = port.lcm->subscribeFunction(
          fence,
          +[](const lcm::ReceiveBuffer* rbuf, const std::string&, Port* p) {
            ++p->fence_counters->received;
            std::uint64_t id = 0;
            if (rbuf->data_size == sizeof id) std::memcpy(&id, rbuf->data, sizeof id);
            if (rbuf->data_size != sizeof id || id != p->fence_nonce)
              return void(++p->fence_counters->decode_failures);  // not ours: counted
            ++p->fence_counters->decoded;
            p->fence_back = true;
          },
          &port);
      if (s == nullptr)
        throw std::runtime_error(fmt::format("LCM: cannot subscribe to '{}' on '{}'", fence, url));
      port.fence_subscribed = true;
    }
    port.fence_nonce = nonce;
    port.fence_back = false;
    // Sent again every 20 ms, as UDP may drop one; any copy will do, as each was sent after
    // everything the call must handle. The socket is FIFO: once the fence is handled, so
    // is everything that arrived before it.
    std::int64_t next_send = monotonic_ns();
    while (!port.fence_back) {
      const std::int64_t now = monotonic_ns();
      if (now >= deadline) {
        all_back = false;
        break;
      }
      if (now >= next_send) {
        if (port.lcm->publish(fence, &nonce, sizeof nonce) != 0) {
          all_back = false;
          break;
        }
        next_send = now + kFenceResendNs;
      }
      pollfd pfd{port.lcm->getFileno(), POLLIN, 0};
      const std::int64_t wait = std::min(deadline, next_send) - now;
      if (::poll(&pfd, 1, static_cast<int>((wait + 999'999) / 1'000'000)) > 0 &&
          (pfd.revents & POLLIN))
        handle_ready(port);
    }
  }
  return all_back;
}

void LcmBus::attach(EventLoop& loop) {
  if (loop_ == &loop) return;
  detach();
  loop_ = &loop;
  for (auto& entry : ports_) {
    Port& port = entry.second;  // a lambda cannot capture a structured binding in clang 14
    if (port.receiving)
      loop.add_reader(port.lcm->getFileno(), [this, &port] { handle_ready(port); });
  }
}

void LcmBus::detach() {
  if (loop_ == nullptr) return;
  for (auto& [url, port] : ports_)
    if (port.receiving) loop_->remove_reader(port.lcm->getFileno());
  loop_ = nullptr;
}

void LcmBus::open_for_publishing(const std::string& channel) { port_of(channel); }

lcm::LCM& LcmBus::lcm_for(const std::string& channel) {
  Port& port = port_of(channel);
  start_receiving(port);
  return *port.lcm;
}

void LcmBus::subscribe_every_channel(void (*handler)(const lcm::ReceiveBuffer*, const std::string&,
                                                     void*),
                                     void* user, int queue_capacity) {
  // Every port a channel can have, not only those in use: a datagram on a name nobody
  // here expects is on the bus too.
  if (is_udpm(url_))
    for (int offset = 1; offset <= kLcmPortSpan; ++offset) open_port(port_url(url_, offset));
  const EveryChannel every{handler, user, queue_capacity};
  for (auto& [url, port] : ports_)
    if (port.receiving) subscribe_every_channel_on(port, every);
  every_channel_.push_back(every);
  for (auto& [url, port] : ports_) start_receiving(port);  // subscribes every_channel_
}

bool LcmBus::publish_bytes(const std::string& channel, const void* data, std::size_t size) {
  ChannelCounters& c = counters_[channel];
  if (size > std::numeric_limits<unsigned int>::max() ||
      port_of(channel).lcm->publish(channel, data, static_cast<unsigned int>(size)) != 0) {
    ++c.publish_failures;
    return false;
  }
  ++c.published;
  return true;
}

ControlAuthenticator& LcmBus::require_authenticator(const std::string& channel) const {
  if (auth_ == nullptr)
    throw std::logic_error(fmt::format(
        "LCM: '{}' is on the authenticated control plane, and this bus has no key", channel));
  return *auth_;
}

ChannelCounters LcmBus::counters(const std::string& channel) const {
  const auto it = counters_.find(channel);
  return it == counters_.end() ? ChannelCounters{} : it->second;
}

void LcmBus::add_raw_subscription(
    const std::string& channel,
    std::function<void(const lcm::ReceiveBuffer&, ChannelCounters&)> deliver) {
  auto sub = std::make_unique<RawSubscription>();
  sub->bus = this;
  sub->counters = &counters_[channel];
  sub->deliver = std::move(deliver);
  Port& port = port_of(channel);
  lcm::Subscription* s = port.lcm->subscribeFunction(channel, &LcmBus::on_raw, sub.get());
  if (s == nullptr)
    throw std::runtime_error(
        fmt::format("LCM: cannot subscribe to '{}' on '{}'", channel, port.url));
  s->setQueueCapacity(kSubscriptionQueueCapacity);
  subscriptions_.push_back(std::move(sub));
  start_receiving(port);
}

void LcmBus::on_raw(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/,
                    RawSubscription* sub) {
  ++sub->counters->received;
  // Unwinding through lcm_handle() would leave LCM's internal lock held; rethrown later.
  try {
    sub->deliver(*rbuf, *sub->counters);
  } catch (...) {
    if (!sub->bus->handler_error_) sub->bus->handler_error_ = std::current_exception();
  }
}

}  // namespace ncs::transport
