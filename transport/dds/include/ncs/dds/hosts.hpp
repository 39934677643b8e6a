// Several "hosts" on one machine: one network namespace per host, each joined by a veth pair
// to a bridge, so LCM (TTL 1) and DDS traffic really crosses interfaces. Root only, and only
// from inside a private network namespace (the bridge lives there, never on the host).
#pragma once

#include <sys/types.h>

#include <string>
#include <utility>
#include <vector>

#include "ncs/transport/file_descriptor.hpp"

namespace ncs::dds {

/// The LCM URL for processes on different hosts: TTL 1 reaches the bridge's subnet.
inline constexpr const char* kMultiHostLcmUrl = "udpm://239.255.76.67:7667?ttl=1";

class HostNetwork {
 public:
  struct Host {
    std::string name;
    std::string address;      ///< 10.77.0.<i+1>, on `interface` inside the host
    std::string interface;    ///< "eth0" inside the host's namespace
    std::string bridge_port;  ///< the veth's peer on the bridge, "ncsv<i>"
    transport::FileDescriptor
        netns;  ///< the namespace (kept alive by this descriptor), for setns(2)
  };

  static constexpr const char* kBridge = "ncsbr0";
  static constexpr const char* kSubnet = "10.77.0.0/24";
  static constexpr const char* kBridgeAddress = "10.77.0.254";  ///< the launcher's own

  /// Set to "off", HostNetwork refuses to build (a launcher then prints the command lines to
  /// start each process by hand on real hosts).
  static constexpr const char* kHostNamespacesEnv = "NCS_HOST_NAMESPACES";

  /// Builds the namespaces and links over rtnetlink (bridge with multicast snooping off,
  /// so multicast floods without an IGMP querier; lo and eth0 up, 224.0.0.0/4 routed to
  /// eth0). The calling namespace gets kBridgeAddress on the bridge and its multicast route
  /// moved there, so a launcher here reaches every host. Throws naming the failed step and
  /// interface, and refuses outside a private network namespace or with
  /// NCS_HOST_NAMESPACES=off. At most 200 hosts.
  explicit HostNetwork(const std::vector<std::string>& host_names);
  /// Closes the namespaces (each goes with the last descriptor or process in it) and deletes
  /// the bridge.
  ~HostNetwork();
  HostNetwork(const HostNetwork&) = delete;
  HostNetwork& operator=(const HostNetwork&) = delete;

  [[nodiscard]] const std::vector<Host>& hosts() const { return hosts_; }
  /// Throws std::out_of_range naming the host.
  [[nodiscard]] const Host& host(const std::string& name) const;

  /// Moves the calling process into `host`'s namespace (setns). Async-signal-safe, for a
  /// forked child before exec: returns 0 or the errno.
  [[nodiscard]] int enter(const Host& host) const noexcept;
  /// The environment a process on `host` needs: NCS_DDS_INTERFACE=eth0.
  [[nodiscard]] static std::vector<std::string> environment(const Host& host);

  /// "plant=field,estimator=control,controller=control": process=host pairs (lower-case
  /// names, as NCS_HOSTS or a scenario's [hosts] give them). Throws naming a bad entry.
  static std::vector<std::pair<std::string, std::string>> parse_placements(const std::string& spec);
  /// The distinct hosts of `placements`, in order of first appearance.
  static std::vector<std::string> hosts_of(
      const std::vector<std::pair<std::string, std::string>>& placements);
  /// Puts `process` on `host` (which must exist); for a launcher's fork.
  void place(const std::string& process, const std::string& host);
  /// Between fork and exec (no allocation): moves the calling process into the namespace of
  /// `process`'s host; 0, or the errno of setns. A process placed nowhere stays put (0).
  [[nodiscard]] int enter_host_of(const char* process) const noexcept;
  /// "NCS_DDS_INTERFACE=eth0" for a placed process (to add to its environment), else null.
  [[nodiscard]] const char* environment_of(const char* process) const noexcept;

 private:
  void teardown() noexcept;

  struct Placement {
    std::string process;
    std::size_t host;         // index into hosts_
    std::string environment;  // NCS_DDS_INTERFACE=<interface>
  };
  [[nodiscard]] const Placement* placement(const char* process) const noexcept;

  std::vector<Host> hosts_;
  std::vector<Placement> placements_;
  bool bridge_created_ = false;
};

}  // namespace ncs::dds
