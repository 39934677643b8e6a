// vcan interfaces over rtnetlink (the same as `ip link add type vcan`), through RouteNetlink.
#include "ncs/launch/vcan.hpp"

#include <fmt/format.h>
#include <net/if.h>
#include <net/if_arp.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/netlink.hpp"

namespace ncs {

namespace {

using transport::check_syscall;
using transport::FileDescriptor;
using transport::RouteNetlink;

constexpr int kCanMtu = 16;    // sizeof(struct can_frame)
constexpr int kCanFdMtu = 72;  // sizeof(struct canfd_frame)

// Runs one rtnetlink request; the kernel's errno, 0 on success.
template <typename Request>
int attempt(Request&& request) {
  try {
    request();
    return 0;
  } catch (const transport::NetlinkError& e) {
    return e.code().value();
  }
}

std::string explain(int err, const std::string& iface, const std::string& action) {
  switch (err) {
    case EPERM:
    case EACCES:
      return fmt::format(
          "{} {}: not permitted; needs CAP_NET_ADMIN (run as root, or inside "
          "`unshare -rn` for a private namespace)",
          action, iface);
    case EOPNOTSUPP:
    case ENOENT:
      return fmt::format(
          "{} {}: this kernel has no vcan (\"Unknown device type\"): load the vcan "
          "module (modprobe vcan), or run the vcan tests through tests/vcan/vm",
          action, iface);
    default:
      return fmt::format("{} {}: {}", action, iface, std::strerror(err));
  }
}

void check_name(const std::string& iface) {
  if (iface.empty() || iface.size() >= IFNAMSIZ || iface.find('/') != std::string::npos ||
      iface.find(' ') != std::string::npos)
    throw VcanError(fmt::format("'{}' is not an interface name (1 to {} characters, no '/')", iface,
                                IFNAMSIZ - 1));
}

// A CAN device refuses an MTU change while up (EBUSY): down, MTU, up.
int configure(RouteNetlink& netlink, const std::string& iface, int mtu) {
  if (const int err = attempt([&] { netlink.set_up(iface, false); })) return err;
  if (const int err = attempt([&] { netlink.set_mtu(iface, mtu); })) return err;
  return attempt([&] { netlink.set_up(iface, true); });
}

int create(RouteNetlink& netlink, const std::string& iface, int mtu) {
  return attempt([&] { netlink.add_link(iface, "vcan", mtu, true); });
}

// By ioctl, not /sys: sysfs shows the namespace it was mounted in, not the caller's.
bool is_can(const std::string& iface) {
  const FileDescriptor sock(check_syscall(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0),
                                          "socket(AF_INET) to look at " + iface));
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, iface.c_str(), iface.size());
  if (::ioctl(sock.get(), SIOCGIFHWADDR, &ifr) < 0) return false;
  return ifr.ifr_hwaddr.sa_family == ARPHRD_CAN;
}

// The MTU of `iface` when it is up, else -1.
int current_mtu_if_up(const std::string& iface) {
  const FileDescriptor sock(check_syscall(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0),
                                          "socket(AF_INET) to look at " + iface));
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, iface.c_str(), iface.size());
  if (::ioctl(sock.get(), SIOCGIFFLAGS, &ifr) < 0 || (ifr.ifr_flags & IFF_UP) == 0) return -1;
  if (::ioctl(sock.get(), SIOCGIFMTU, &ifr) < 0) return -1;
  return ifr.ifr_mtu;
}

}  // namespace

void vcan_up(const std::string& iface, bool fd) {
  check_name(iface);
  const int mtu = fd ? kCanFdMtu : kCanMtu;
  RouteNetlink netlink;
  int err = create(netlink, iface, mtu);
  if (err == EEXIST) {
    if (!is_can(iface))
      throw VcanError(
          fmt::format("create {}: an interface of that name exists and is not CAN", iface));
    // Already as wanted: leave it alone, so sockets other processes opened on it stay usable.
    err = current_mtu_if_up(iface) == mtu ? 0 : configure(netlink, iface, mtu);
  }
  if (err != 0) throw VcanError(explain(err, iface, "create"));
}

bool vcan_down(const std::string& iface) {
  check_name(iface);
  if (::if_nametoindex(iface.c_str()) == 0) return false;
  if (!is_can(iface))
    throw VcanError(fmt::format("remove {}: not a CAN interface, left alone", iface));
  RouteNetlink netlink;
  const int err = attempt([&] { netlink.delete_link(iface); });
  if (err == ENODEV) return false;
  if (err != 0) throw VcanError(explain(err, iface, "remove"));
  return true;
}

bool vcan_supported() {
  const std::string probe = fmt::format("ncsprobe{}", ::getpid() % 100000);
  RouteNetlink netlink;
  if (create(netlink, probe, kCanMtu) != 0) return false;
  attempt([&] { netlink.delete_link(probe); });
  return true;
}

int run_vcan(const VcanCommand& cmd, std::ostream& out, std::ostream& err) {
  int status = 0;
  for (const auto& iface : cmd.ifaces) {
    try {
      if (cmd.up) {
        vcan_up(iface, cmd.fd);
        out << fmt::format("{}: up, {} (MTU {})\n", iface, cmd.fd ? "CAN FD" : "classic CAN",
                           cmd.fd ? kCanFdMtu : kCanMtu);
      } else if (vcan_down(iface)) {
        out << fmt::format("{}: removed\n", iface);
      } else {
        out << fmt::format("{}: not present\n", iface);
      }
    } catch (const std::exception& e) {
      err << "ncs vcan: " << e.what() << '\n';
      status = 1;
    }
  }
  return status;
}

}  // namespace ncs
