// LcmBus: LCM instance, raw subscriptions with own decoding, counters, event-loop hookup.
#include "ncs/transport/lcm_bus.hpp"

#include <fmt/format.h>

#include <limits>
#include <stdexcept>
#include <utility>

#include "ncs/transport/event_loop.hpp"

namespace ncs::transport {

LcmBus::LcmBus(const std::string& url) : url_(url), lcm_(url) {
  if (!lcm_.good())
    throw std::runtime_error(fmt::format(
        "LCM: cannot open '{}' (for udpm on one host, lo needs multicast and a route for "
        "224.0.0.0/4; see ncs::transport::enter_private_network_namespace)",
        url_));
}

LcmBus::~LcmBus() { detach(); }

int LcmBus::fd() { return lcm_.getFileno(); }

void LcmBus::handle_ready() {
  const int rc = lcm_.handleTimeout(0);
  if (handler_error_) std::rethrow_exception(std::exchange(handler_error_, nullptr));
  if (rc < 0) throw std::runtime_error(fmt::format("LCM: handle failed on '{}'", url_));
}

void LcmBus::attach(EventLoop& loop) {
  if (loop_ == &loop) return;
  detach();
  loop.add_reader(fd(), [this] { handle_ready(); });
  loop_ = &loop;
}

void LcmBus::detach() {
  if (loop_ == nullptr) return;
  loop_->remove_reader(fd());
  loop_ = nullptr;
}

bool LcmBus::publish_bytes(const std::string& channel, const void* data, std::size_t size) {
  ChannelCounters& c = counters_[channel];
  if (size > std::numeric_limits<unsigned int>::max() ||
      lcm_.publish(channel, data, static_cast<unsigned int>(size)) != 0) {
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
  lcm::Subscription* s = lcm_.subscribeFunction(channel, &LcmBus::on_raw, sub.get());
  if (s == nullptr)
    throw std::runtime_error(fmt::format("LCM: cannot subscribe to '{}' on '{}'", channel, url_));
  s->setQueueCapacity(kSubscriptionQueueCapacity);
  subscriptions_.push_back(std::move(sub));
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
