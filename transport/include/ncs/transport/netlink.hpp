// Links, addresses and routes over rtnetlink (libnl-route-3), in any network namespace.
#pragma once

#include <memory>
#include <string>
#include <system_error>

struct nl_sock;

namespace ncs::transport {

/// A failed rtnetlink request. what() names the operation and the interface; code() is the
/// errno the kernel gave (as libnl reports it: EPERM, EEXIST, ENODEV, EOPNOTSUPP, ...).
class NetlinkError : public std::system_error {
 public:
  NetlinkError(int err, const std::string& what)
      : std::system_error(err, std::generic_category(), what) {}
};

/// One rtnetlink socket. Every request acts in the network namespace the socket was opened in,
/// whichever thread later uses it. Each call throws NetlinkError on failure.
class RouteNetlink {
 public:
  /// In the calling thread's network namespace.
  RouteNetlink();
  /// In the namespace of `netns_fd` (/proc/<pid>/ns/net or a HostNetwork host's): a helper
  /// thread enters it to open the socket, so the caller's namespace never changes.
  explicit RouteNetlink(int netns_fd);
  ~RouteNetlink();
  RouteNetlink(RouteNetlink&&) noexcept;
  RouteNetlink& operator=(RouteNetlink&&) noexcept;

  /// The interface index of `iface`, or 0 when there is none.
  [[nodiscard]] int index_of(const std::string& iface);

  /// Sets or clears IFF_UP (and with `multicast`, sets IFF_MULTICAST).
  void set_up(const std::string& iface, bool up, bool multicast = false);
  /// Sets the MTU [bytes].
  void set_mtu(const std::string& iface, int mtu);
  /// Enslaves `port` to `bridge` and brings the port up.
  void set_master(const std::string& port, const std::string& bridge);

  /// Creates an interface of `kind` ("vcan", ...), with `mtu` [bytes] when > 0, up or not.
  void add_link(const std::string& iface, const std::string& kind, int mtu, bool up);
  /// Creates a bridge; multicast snooping off floods multicast without an IGMP querier.
  void add_bridge(const std::string& bridge, bool multicast_snooping);
  /// Creates a veth pair `iface` <-> `peer`, the peer moved into `peer_netns_fd`'s namespace.
  void add_veth(const std::string& iface, const std::string& peer, int peer_netns_fd);
  /// Deletes an interface.
  void delete_link(const std::string& iface);

  /// Adds an IPv4 address with its prefix, "10.77.0.1/24".
  void add_address(const std::string& iface, const std::string& address);
  /// Routes `destination` ("224.0.0.0/4") to `iface` (scope link, main table); `replace`
  /// overwrites an existing route, otherwise one that exists is an error (EEXIST).
  void add_route(const std::string& destination, const std::string& iface, bool replace);

 private:
  struct SocketDeleter {
    void operator()(nl_sock* sock) const noexcept;
  };
  std::unique_ptr<nl_sock, SocketDeleter> sock_;
};

}  // namespace ncs::transport
