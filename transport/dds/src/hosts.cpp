#include "ncs/dds/hosts.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "ncs/dds/config.hpp"

namespace ncs::dds {

namespace {

int wait_exit(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

void run_ip(const std::vector<std::string>& args, int netns_fd) {
  std::vector<std::string> full{"ip"};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string line = fmt::format("{}", fmt::join(full, " "));
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(fmt::format("fork({}): {}", line, std::strerror(errno)));
  if (pid == 0) {
    if (netns_fd >= 0 && ::setns(netns_fd, CLONE_NEWNET) != 0) ::_exit(126);
    ::execvp("ip", argv.data());
    ::_exit(127);
  }
  const int code = wait_exit(pid);
  if (code != 0)
    throw std::runtime_error(fmt::format("`{}` failed (exit {}{})", line, code,
                                         code == 127   ? ": iproute2's ip not found"
                                         : code == 126 ? ": setns failed"
                                                       : ""));
}

HostNetwork::HostNetwork(const std::vector<std::string>& host_names) {
  if (!in_private_network_namespace())
    throw std::runtime_error(
        "host namespaces: refusing to build a bridge outside a private network namespace");
  if (host_names.empty() || host_names.size() > 200)
    throw std::runtime_error(
        fmt::format("host namespaces: {} hosts (1..200 supported)", host_names.size()));
  try {
    run_ip({"link", "add", kBridge, "type", "bridge", "mcast_snooping", "0"});
    bridge_created_ = true;
    run_ip({"link", "set", kBridge, "up", "multicast", "on"});
    run_ip({"addr", "add", std::string(kBridgeAddress) + "/24", "dev", kBridge});
    run_ip({"route", "replace", "224.0.0.0/4", "dev", kBridge});
    for (std::size_t i = 0; i < host_names.size(); ++i) {
      Host h;
      h.name = host_names[i];
      h.address = fmt::format("10.77.0.{}", i + 1);
      h.interface = "eth0";
      h.bridge_port = fmt::format("ncsv{}", i);
      // The holder: a child alone in a new network namespace, asleep until we end it.
      int ready[2];
      if (::pipe2(ready, O_CLOEXEC) != 0)
        throw std::runtime_error(fmt::format("pipe2(host {}): {}", h.name, std::strerror(errno)));
      const pid_t parent = ::getpid();
      const pid_t pid = ::fork();
      if (pid < 0) {
        ::close(ready[0]);
        ::close(ready[1]);
        throw std::runtime_error(fmt::format("fork(host {}): {}", h.name, std::strerror(errno)));
      }
      if (pid == 0) {
        ::close(ready[0]);
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        const char ok = ::getppid() == parent && ::unshare(CLONE_NEWNET) == 0 ? 1 : 0;
        [[maybe_unused]] const ssize_t w = ::write(ready[1], &ok, 1);
        ::close(ready[1]);
        if (ok == 0) ::_exit(1);
        for (;;) ::pause();
      }
      ::close(ready[1]);
      char ok = 0;
      ssize_t n;
      do {
        n = ::read(ready[0], &ok, 1);
      } while (n < 0 && errno == EINTR);
      ::close(ready[0]);
      h.holder = pid;
      hosts_.push_back(std::move(h));
      Host& host = hosts_.back();
      if (n != 1 || ok != 1)
        throw std::runtime_error(
            fmt::format("unshare(CLONE_NEWNET) for host {} failed", host.name));
      const std::string ns_path = fmt::format("/proc/{}/ns/net", pid);
      host.netns.reset(::open(ns_path.c_str(), O_RDONLY | O_CLOEXEC));
      if (!host.netns.valid())
        throw std::runtime_error(fmt::format("open({}): {}", ns_path, std::strerror(errno)));
      run_ip({"link", "add", host.bridge_port, "type", "veth", "peer", "name", host.interface,
              "netns", std::to_string(pid)});
      run_ip({"link", "set", host.bridge_port, "master", kBridge, "up"});
      const int fd = host.netns.get();
      run_ip({"link", "set", "lo", "up"}, fd);
      run_ip({"link", "set", host.interface, "up", "multicast", "on"}, fd);
      run_ip({"addr", "add", host.address + "/24", "dev", host.interface}, fd);
      run_ip({"route", "add", "224.0.0.0/4", "dev", host.interface}, fd);
    }
  } catch (...) {
    teardown();
    throw;
  }
}

HostNetwork::~HostNetwork() { teardown(); }

void HostNetwork::teardown() noexcept {
  for (Host& h : hosts_) {
    h.netns.reset();
    if (h.holder > 0) {
      ::kill(h.holder, SIGKILL);
      wait_exit(h.holder);
      h.holder = -1;
    }
  }
  hosts_.clear();
  if (bridge_created_) {
    bridge_created_ = false;
    try {
      run_ip({"link", "del", kBridge});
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
