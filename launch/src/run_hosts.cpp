#include "run_hosts.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <string_view>

#include "ncs/dds/config.hpp"
#include "ncs/dds/security.hpp"
#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/protocol.hpp"

extern char** environ;

namespace ncs {

std::unique_ptr<dds::HostNetwork> build_run_hosts(const Scenario& s,
                                                  const std::vector<std::string>& processes,
                                                  std::ostream& err) {
  std::vector<std::pair<std::string, std::string>> placements;
  for (const auto& name : processes) placements.emplace_back(name, s.hosts.at(name));
  auto hosts = std::make_unique<dds::HostNetwork>(dds::HostNetwork::hosts_of(placements));
  for (const auto& [process, host] : placements) hosts->place(process, host);
  // The launcher's DDS mirrors listen on the bridge, which reaches every host.
  if (::setenv(dds::kInterfaceEnv, dds::HostNetwork::kBridge, 1) != 0)
    transport::throw_errno(errno, "setenv(NCS_DDS_INTERFACE)");
  for (const auto& h : hosts->hosts()) {
    std::vector<std::string> on;
    for (const auto& [process, host] : placements)
      if (host == h.name) on.push_back(process);
    fmt::print(err, "ncs run: host {} ({} on {}): {}\n", h.name, h.address, h.interface,
               fmt::join(on, ", "));
  }
  return hosts;
}

std::string make_run_pki(const std::string& run_dir, const std::vector<std::string>& processes,
                         std::ostream& err) {
  const std::string dir =
      std::filesystem::absolute(std::filesystem::path(run_dir.empty() ? "." : run_dir) / "pki")
          .string();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);  // the last run's, whose CA has expired or will
  if (ec) throw std::runtime_error(fmt::format("cannot remove {}: {}", dir, ec.message()));
  const dds::ThrowAwayPki pki(dir);
  for (const auto& name : processes) (void)pki.identity(name);
  (void)pki.identity("launcher");
  if (::setenv("NCS_DDS_SECURITY_DIR", dir.c_str(), 1) != 0 ||
      ::setenv("NCS_DDS_IDENTITY", "launcher", 1) != 0)
    transport::throw_errno(errno, "setenv(NCS_DDS_SECURITY_DIR, NCS_DDS_IDENTITY)");
  fmt::print(err, "ncs run: DDS Security on, throw-away PKI in {}\n", dir);
  return dir;
}

std::vector<std::string> child_environment(const std::string& name, const dds::HostNetwork* hosts,
                                           const std::string& pki_dir) {
  const char* host_env = hosts ? hosts->environment_of(name.c_str()) : nullptr;
  const bool secured = !pki_dir.empty();
  const auto replaced = [&](std::string_view entry) {
    const auto is = [&](std::string_view key) {
      return entry.size() > key.size() && entry.substr(0, key.size()) == key &&
             entry[key.size()] == '=';
    };
    // What the launcher hands each child out of band (keys, design): values the launcher
    // itself inherited are not this run's, so no child sees them.
    const bool out_of_band = is(transport::kControlKeyFdEnv) || is(transport::kControlKeyFileEnv) ||
                             is(transport::kDesignFdEnv);
    return out_of_band || (host_env != nullptr && is(dds::kInterfaceEnv)) ||
           (secured && (is("NCS_DDS_SECURITY_DIR") || is("NCS_DDS_IDENTITY")));
  };
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e)
    if (!replaced(*e)) env.emplace_back(*e);
  if (host_env != nullptr) env.emplace_back(host_env);
  if (secured) {
    env.push_back("NCS_DDS_SECURITY_DIR=" + pki_dir);
    env.push_back("NCS_DDS_IDENTITY=" + name);
  }
  return env;
}

}  // namespace ncs
