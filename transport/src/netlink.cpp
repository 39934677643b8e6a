// RouteNetlink over libnl-route-3: one library for every link, address and route the testbed
// configures (private namespaces, host bridges, vcan), instead of hand-built messages.
#include "ncs/transport/netlink.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <linux/if_link.h>
#include <net/if.h>
#include <netlink/netlink.h>
#include <netlink/route/addr.h>
#include <netlink/route/link.h>
#include <netlink/route/link/veth.h>
#include <netlink/route/nexthop.h>
#include <netlink/route/route.h>
#include <sched.h>
#include <sys/socket.h>

#include <cerrno>
#include <exception>
#include <thread>

namespace ncs::transport {

namespace {

// libnl turns the kernel's errno into its own codes; back to errno, so callers test the
// same values as for any syscall.
int errno_of(int nl_error) {
  switch (nl_error < 0 ? -nl_error : nl_error) {
    case NLE_PERM:
      return EPERM;
    case NLE_NOACCESS:
      return EACCES;
    case NLE_EXIST:
      return EEXIST;
    case NLE_NODEV:
      return ENODEV;
    case NLE_OBJ_NOTFOUND:
      return ENOENT;
    case NLE_OPNOTSUPP:
      return EOPNOTSUPP;
    case NLE_BUSY:
      return EBUSY;
    case NLE_INVAL:
      return EINVAL;
    case NLE_RANGE:
      return ERANGE;
    case NLE_NOMEM:
      return ENOMEM;
    case NLE_AGAIN:
      return EAGAIN;
    case NLE_INTR:
      return EINTR;
    case NLE_NOADDR:
      return EADDRNOTAVAIL;
    case NLE_AF_NOSUPPORT:
      return EAFNOSUPPORT;
    case NLE_PROTO_MISMATCH:
      return EPROTONOSUPPORT;
    case NLE_BAD_SOCK:
      return EBADF;
    default:
      return EIO;
  }
}

void check(int nl_result, const std::string& what) {
  if (nl_result < 0) throw NetlinkError(errno_of(nl_result), what);
}

struct LinkPut {
  void operator()(rtnl_link* l) const noexcept { rtnl_link_put(l); }
};
using Link = std::unique_ptr<rtnl_link, LinkPut>;
struct AddrPut {
  void operator()(nl_addr* a) const noexcept { nl_addr_put(a); }
};
using Address = std::unique_ptr<nl_addr, AddrPut>;

Link new_link(const std::string& what) {
  Link l(rtnl_link_alloc());
  if (!l) throw NetlinkError(ENOMEM, what);
  return l;
}

Address parse_ipv4(const std::string& text, const std::string& what) {
  nl_addr* a = nullptr;
  check(nl_addr_parse(text.c_str(), AF_INET, &a), what + ": '" + text + "' is no IPv4 prefix");
  return Address(a);
}

nl_sock* open_socket() {
  nl_sock* sock = nl_socket_alloc();
  if (sock == nullptr) throw NetlinkError(ENOMEM, "nl_socket_alloc(rtnetlink)");
  if (const int err = nl_connect(sock, NETLINK_ROUTE); err < 0) {
    nl_socket_free(sock);
    throw NetlinkError(errno_of(err), "connect(NETLINK_ROUTE)");
  }
  return sock;
}

}  // namespace

void RouteNetlink::SocketDeleter::operator()(nl_sock* sock) const noexcept {
  nl_socket_free(sock);  // closes it as well
}

RouteNetlink::RouteNetlink() : sock_(open_socket()) {}

RouteNetlink::RouteNetlink(int netns_fd) {
  // A network namespace is per thread: a short-lived thread enters it and opens the socket,
  // which stays bound to that namespace.
  std::exception_ptr failure;
  std::thread([&] {
    try {
      if (::setns(netns_fd, CLONE_NEWNET) != 0)
        throw NetlinkError(errno, "setns(network namespace for rtnetlink)");
      sock_.reset(open_socket());
    } catch (...) {
      failure = std::current_exception();
    }
  }).join();
  if (failure) std::rethrow_exception(failure);
}

RouteNetlink::~RouteNetlink() = default;
RouteNetlink::RouteNetlink(RouteNetlink&&) noexcept = default;
RouteNetlink& RouteNetlink::operator=(RouteNetlink&&) noexcept = default;

int RouteNetlink::index_of(const std::string& iface) {
  rtnl_link* l = nullptr;
  const int err = rtnl_link_get_kernel(sock_.get(), 0, iface.c_str(), &l);
  if (err == -NLE_NODEV || err == -NLE_OBJ_NOTFOUND) return 0;
  check(err, "look up " + iface);
  const Link link(l);
  return rtnl_link_get_ifindex(link.get());
}

namespace {

// The kernel's view of `iface`, for rtnl_link_change.
Link existing(nl_sock* sock, const std::string& iface, const std::string& what) {
  rtnl_link* l = nullptr;
  check(rtnl_link_get_kernel(sock, 0, iface.c_str(), &l), what);
  return Link(l);
}

}  // namespace

void RouteNetlink::set_up(const std::string& iface, bool up, bool multicast) {
  const std::string what =
      fmt::format("set {} {}{}", iface, up ? "up" : "down", multicast ? " multicast on" : "");
  const Link current = existing(sock_.get(), iface, what);
  const Link change = new_link(what);
  if (up)
    rtnl_link_set_flags(change.get(), IFF_UP);
  else
    rtnl_link_unset_flags(change.get(), IFF_UP);
  if (multicast) rtnl_link_set_flags(change.get(), IFF_MULTICAST);
  check(rtnl_link_change(sock_.get(), current.get(), change.get(), 0), what);
}

void RouteNetlink::set_mtu(const std::string& iface, int mtu) {
  const std::string what = fmt::format("set {} mtu {}", iface, mtu);
  const Link current = existing(sock_.get(), iface, what);
  const Link change = new_link(what);
  rtnl_link_set_mtu(change.get(), static_cast<unsigned>(mtu));
  check(rtnl_link_change(sock_.get(), current.get(), change.get(), 0), what);
}

void RouteNetlink::set_master(const std::string& port, const std::string& bridge) {
  const std::string what = fmt::format("set {} master {} up", port, bridge);
  const Link current = existing(sock_.get(), port, what);
  const Link master = existing(sock_.get(), bridge, what);
  const Link change = new_link(what);
  rtnl_link_set_master(change.get(), rtnl_link_get_ifindex(master.get()));
  rtnl_link_set_flags(change.get(), IFF_UP);
  check(rtnl_link_change(sock_.get(), current.get(), change.get(), 0), what);
}

void RouteNetlink::add_link(const std::string& iface, const std::string& kind, int mtu, bool up) {
  const std::string what = fmt::format("add {} type {}", iface, kind);
  const Link link = new_link(what);
  rtnl_link_set_name(link.get(), iface.c_str());
  check(rtnl_link_set_type(link.get(), kind.c_str()), what);
  if (mtu > 0) rtnl_link_set_mtu(link.get(), static_cast<unsigned>(mtu));
  if (up) rtnl_link_set_flags(link.get(), IFF_UP);
  check(rtnl_link_add(sock_.get(), link.get(), NLM_F_CREATE | NLM_F_EXCL), what);
}

void RouteNetlink::add_bridge(const std::string& bridge, bool multicast_snooping) {
  // libnl 3.7 has no setter for the bridge's IFLA_BR_MCAST_SNOOPING: the request is built with
  // its message API instead.
  const std::string what =
      fmt::format("add {} type bridge mcast_snooping {}", bridge, multicast_snooping ? 1 : 0);
  nl_msg* msg = nlmsg_alloc_simple(RTM_NEWLINK, NLM_F_CREATE | NLM_F_EXCL);
  if (msg == nullptr) throw NetlinkError(ENOMEM, what);
  ifinfomsg info{};
  info.ifi_family = AF_UNSPEC;
  nlattr* linkinfo = nullptr;
  nlattr* data = nullptr;
  const bool built = nlmsg_append(msg, &info, sizeof info, NLMSG_ALIGNTO) == 0 &&
                     nla_put_string(msg, IFLA_IFNAME, bridge.c_str()) == 0 &&
                     (linkinfo = nla_nest_start(msg, IFLA_LINKINFO)) != nullptr &&
                     nla_put_string(msg, IFLA_INFO_KIND, "bridge") == 0 &&
                     (data = nla_nest_start(msg, IFLA_INFO_DATA)) != nullptr &&
                     nla_put_u8(msg, IFLA_BR_MCAST_SNOOPING, multicast_snooping ? 1 : 0) == 0 &&
                     nla_nest_end(msg, data) == 0 && nla_nest_end(msg, linkinfo) == 0;
  if (!built) {
    nlmsg_free(msg);
    throw NetlinkError(EMSGSIZE, what);
  }
  check(nl_send_sync(sock_.get(), msg), what);  // frees msg
}

void RouteNetlink::add_veth(const std::string& iface, const std::string& peer, int peer_netns_fd) {
  const std::string what =
      fmt::format("add {} type veth peer name {} (in another namespace)", iface, peer);
  rtnl_link* veth = rtnl_link_veth_alloc();
  if (veth == nullptr) throw NetlinkError(ENOMEM, what);
  rtnl_link* other = rtnl_link_veth_get_peer(veth);
  rtnl_link_set_name(veth, iface.c_str());
  rtnl_link_set_name(other, peer.c_str());
  rtnl_link_set_ns_fd(other, peer_netns_fd);
  const int err = rtnl_link_add(sock_.get(), veth, NLM_F_CREATE | NLM_F_EXCL);
  rtnl_link_put(other);
  rtnl_link_veth_release(veth);
  check(err, what);
}

void RouteNetlink::delete_link(const std::string& iface) {
  const std::string what = "delete " + iface;
  const Link link = new_link(what);
  rtnl_link_set_name(link.get(), iface.c_str());
  check(rtnl_link_delete(sock_.get(), link.get()), what);
}

void RouteNetlink::add_address(const std::string& iface, const std::string& address) {
  const std::string what = fmt::format("add address {} dev {}", address, iface);
  const int index = index_of(iface);
  if (index == 0) throw NetlinkError(ENODEV, what);
  const Address local = parse_ipv4(address, what);
  rtnl_addr* addr = rtnl_addr_alloc();
  if (addr == nullptr) throw NetlinkError(ENOMEM, what);
  rtnl_addr_set_ifindex(addr, index);
  int err = rtnl_addr_set_local(addr, local.get());  // takes the prefix length as well
  if (err >= 0) err = rtnl_addr_add(sock_.get(), addr, NLM_F_EXCL);
  rtnl_addr_put(addr);
  check(err, what);
}

void RouteNetlink::add_route(const std::string& destination, const std::string& iface,
                             bool replace) {
  const std::string what =
      fmt::format("{} route {} dev {}", replace ? "replace" : "add", destination, iface);
  const int index = index_of(iface);
  if (index == 0) throw NetlinkError(ENODEV, what);
  const Address dst = parse_ipv4(destination, what);
  rtnl_route* route = rtnl_route_alloc();
  if (route == nullptr) throw NetlinkError(ENOMEM, what);
  rtnl_nexthop* hop = rtnl_route_nh_alloc();
  if (hop == nullptr) {
    rtnl_route_put(route);
    throw NetlinkError(ENOMEM, what);
  }
  rtnl_route_nh_set_ifindex(hop, index);
  rtnl_route_add_nexthop(route, hop);  // the route owns it now
  int err = rtnl_route_set_family(route, AF_INET);
  if (err >= 0) err = rtnl_route_set_dst(route, dst.get());
  rtnl_route_set_table(route, RT_TABLE_MAIN);
  rtnl_route_set_scope(route, RT_SCOPE_LINK);
  rtnl_route_set_protocol(route, RTPROT_BOOT);
  rtnl_route_set_type(route, RTN_UNICAST);
  if (err >= 0) err = rtnl_route_add(sock_.get(), route, replace ? NLM_F_REPLACE : NLM_F_EXCL);
  rtnl_route_put(route);
  check(err, what);
}

}  // namespace ncs::transport
