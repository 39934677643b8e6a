#include "ncs/dds/hosts.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "ncs/dds/config.hpp"
#include "ncs/transport/netlink.hpp"

namespace ncs::dds {

namespace {

// A fresh network namespace, kept alive by the returned descriptor alone (no process needs to
// stay in it). A namespace is per thread, so a short-lived thread unshares and opens it; the
// caller's namespace never changes.
transport::FileDescriptor new_network_namespace(const std::string& host) {
  int err = 0;
  transport::FileDescriptor ns;
  std::thread([&] {
    if (::unshare(CLONE_NEWNET) != 0) {
      err = errno;
      return;
    }
    ns.reset(::open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC));
    if (!ns.valid()) err = errno;
  }).join();
  if (err != 0) transport::throw_errno(err, fmt::format("unshare(CLONE_NEWNET) for host {}", host));
  return ns;
}

}  // namespace

HostNetwork::HostNetwork(const std::vector<std::string>& host_names) {
  if (const char* off = std::getenv(kHostNamespacesEnv);
      off != nullptr && std::strcmp(off, "off") == 0)
    throw std::runtime_error(
        fmt::format("host namespaces turned off ({}=off)", kHostNamespacesEnv));
  if (!in_private_network_namespace())
    throw std::runtime_error(
        "host namespaces: refusing to build a bridge outside a private network namespace");
  if (host_names.empty() || host_names.size() > 200)
    throw std::runtime_error(
        fmt::format("host namespaces: {} hosts (1..200 supported)", host_names.size()));
  try {
    transport::RouteNetlink here;
    here.add_bridge(kBridge, false);
    bridge_created_ = true;
    here.set_up(kBridge, true, true);
    here.add_address(kBridge, std::string(kBridgeAddress) + "/24");
    here.add_route("224.0.0.0/4", kBridge, true);
    for (std::size_t i = 0; i < host_names.size(); ++i) {
      Host h;
      h.name = host_names[i];
      h.address = fmt::format("10.77.0.{}", i + 1);
      h.interface = "eth0";
      h.bridge_port = fmt::format("ncsv{}", i);
      h.netns = new_network_namespace(h.name);
      hosts_.push_back(std::move(h));
      const Host& host = hosts_.back();
      here.add_veth(host.bridge_port, host.interface, host.netns.get());
      here.set_master(host.bridge_port, kBridge);
      transport::RouteNetlink inside(host.netns.get());
      inside.set_up("lo", true);
      inside.set_up(host.interface, true, true);
      inside.add_address(host.interface, host.address + "/24");
      inside.add_route("224.0.0.0/4", host.interface, false);
    }
  } catch (...) {
    teardown();
    throw;
  }
}

HostNetwork::~HostNetwork() { teardown(); }

void HostNetwork::teardown() noexcept {
  hosts_.clear();  // each namespace, and the veth end in it, goes with its last descriptor
  if (bridge_created_) {
    bridge_created_ = false;
    try {
      transport::RouteNetlink().delete_link(kBridge);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ncs: %s\n", e.what());  // the namespace dies with the run anyway
    }
  }
}

const HostNetwork::Host& HostNetwork::host(const std::string& name) const {
  for (const Host& h : hosts_)
    if (h.name == name) return h;
  throw std::out_of_range(fmt::format("no host '{}' in this run", name));
}

int HostNetwork::enter(const Host& host) const noexcept {
  return ::setns(host.netns.get(), CLONE_NEWNET) == 0 ? 0 : errno;
}

std::vector<std::string> HostNetwork::environment(const Host& host) {
  return {std::string(kInterfaceEnv) + "=" + host.interface};
}

std::vector<std::pair<std::string, std::string>> HostNetwork::parse_placements(
    const std::string& spec) {
  const auto name_ok = [](const std::string& n) {
    return !n.empty() && n.size() <= 32 &&
           n.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_-") == std::string::npos;
  };
  std::vector<std::pair<std::string, std::string>> out;
  std::size_t begin = 0;
  while (begin <= spec.size()) {
    const std::size_t end = std::min(spec.find(',', begin), spec.size());
    const std::string item = spec.substr(begin, end - begin);
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || !name_ok(item.substr(0, eq)) || !name_ok(item.substr(eq + 1)))
      throw std::runtime_error(fmt::format(
          "hosts: '{}' is not process=host (lower-case letters, digits, _ and -)", item));
    for (const auto& [process, host] : out)
      if (process == item.substr(0, eq))
        throw std::runtime_error(fmt::format("hosts: process '{}' placed twice", process));
    out.emplace_back(item.substr(0, eq), item.substr(eq + 1));
    begin = end + 1;
  }
  return out;
}

std::vector<std::string> HostNetwork::hosts_of(
    const std::vector<std::pair<std::string, std::string>>& placements) {
  std::vector<std::string> names;
  for (const auto& [process, host] : placements)
    if (std::find(names.begin(), names.end(), host) == names.end()) names.push_back(host);
  return names;
}

void HostNetwork::place(const std::string& process, const std::string& host_name) {
  for (std::size_t i = 0; i < hosts_.size(); ++i) {
    if (hosts_[i].name != host_name) continue;
    placements_.push_back({process, i, environment(hosts_[i]).front()});
    return;
  }
  throw std::out_of_range(
      fmt::format("hosts: process {} on unknown host '{}'", process, host_name));
}

const HostNetwork::Placement* HostNetwork::placement(const char* process) const noexcept {
  for (const Placement& p : placements_)
    if (std::strcmp(p.process.c_str(), process) == 0) return &p;
  return nullptr;
}

int HostNetwork::enter_host_of(const char* process) const noexcept {
  const Placement* p = placement(process);
  return p == nullptr ? 0 : enter(hosts_[p->host]);
}

const char* HostNetwork::environment_of(const char* process) const noexcept {
  const Placement* p = placement(process);
  return p == nullptr ? nullptr : p->environment.c_str();
}

}  // namespace ncs::dds
