// rtnetlink RTM_NEWLINK/RTM_DELLINK for vcan interfaces (the same as `ip link add type vcan`).
#include "ncs/launch/vcan.hpp"

#include <fmt/format.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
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

namespace ncs {

namespace {

using transport::check_syscall;
using transport::FileDescriptor;

constexpr int kCanMtu = 16;    // sizeof(struct can_frame)
constexpr int kCanFdMtu = 72;  // sizeof(struct canfd_frame)

// One rtnetlink request (header, ifinfomsg, attributes) in one flat buffer.
class LinkRequest {
 public:
  LinkRequest(unsigned short type, unsigned short flags) {
    header().nlmsg_len = NLMSG_LENGTH(sizeof(ifinfomsg));
    header().nlmsg_type = type;
    header().nlmsg_flags = static_cast<unsigned short>(NLM_F_REQUEST | NLM_F_ACK | flags);
    header().nlmsg_seq = 1;
    info().ifi_family = AF_UNSPEC;
  }
  nlmsghdr& header() { return *reinterpret_cast<nlmsghdr*>(buffer_); }
  ifinfomsg& info() { return *reinterpret_cast<ifinfomsg*>(buffer_ + NLMSG_HDRLEN); }
  const void* data() const { return buffer_; }
  std::size_t size() { return header().nlmsg_len; }

  /// Appends an attribute; returns its offset (for end_nest).
  std::size_t add(unsigned short type, const void* data, std::size_t len) {
    const std::size_t at = NLMSG_ALIGN(header().nlmsg_len);
    if (at + RTA_SPACE(len) > sizeof buffer_) throw std::logic_error("rtnetlink request too long");
    rtattr attr{};
    attr.rta_type = type;
    attr.rta_len = static_cast<unsigned short>(RTA_LENGTH(len));
    std::memcpy(buffer_ + at, &attr, sizeof attr);
    if (len > 0) std::memcpy(buffer_ + at + RTA_LENGTH(0), data, len);
    header().nlmsg_len = static_cast<std::uint32_t>(at + RTA_ALIGN(attr.rta_len));
    return at;
  }
  /// Closes a nested attribute opened by add(type, nullptr, 0) at `at`.
  void end_nest(std::size_t at) {
    rtattr attr{};
    std::memcpy(&attr, buffer_ + at, sizeof attr);
    attr.rta_len = static_cast<unsigned short>(header().nlmsg_len - at);
    std::memcpy(buffer_ + at, &attr, sizeof attr);
  }

 private:
  alignas(nlmsghdr) char buffer_[512] = {};
};

// Sends the request and returns the kernel's errno (0 on success).
int talk(LinkRequest& request, const std::string& what) {
  const FileDescriptor sock(
      check_syscall(::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE),
                    "socket(NETLINK_ROUTE) for " + what));
  sockaddr_nl kernel{};
  kernel.nl_family = AF_NETLINK;
  check_syscall(::sendto(sock.get(), request.data(), request.size(), 0,
                         reinterpret_cast<const sockaddr*>(&kernel), sizeof kernel),
                "sendto(rtnetlink, " + what + ")");
  alignas(nlmsghdr) char reply[1024];
  const ssize_t n = check_syscall(::recv(sock.get(), reply, sizeof reply, 0),
                                  "recv(rtnetlink ack, " + what + ")");
  const auto* header = reinterpret_cast<const nlmsghdr*>(reply);
  if (!NLMSG_OK(header, static_cast<unsigned>(n)) || header->nlmsg_type != NLMSG_ERROR)
    throw VcanError(fmt::format("{}: unexpected rtnetlink reply", what));
  return -static_cast<const nlmsgerr*>(NLMSG_DATA(header))->error;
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

// One RTM_NEWLINK on an existing interface, by name: flags (IFF_UP or 0) and optionally MTU.
int set_link(const std::string& iface, bool up, int mtu) {
  LinkRequest request(RTM_NEWLINK, 0);
  request.info().ifi_flags = up ? IFF_UP : 0;
  request.info().ifi_change = IFF_UP;
  request.add(IFLA_IFNAME, iface.c_str(), iface.size() + 1);
  if (mtu > 0) {
    const std::uint32_t m = static_cast<std::uint32_t>(mtu);
    request.add(IFLA_MTU, &m, sizeof m);
  }
  return talk(request, "configure " + iface);
}

// A CAN device refuses an MTU change while up (EBUSY): down, MTU, up.
int configure(const std::string& iface, int mtu) {
  if (const int err = set_link(iface, false, 0)) return err;
  if (const int err = set_link(iface, false, mtu)) return err;
  return set_link(iface, true, 0);
}

int create(const std::string& iface, int mtu) {
  LinkRequest request(RTM_NEWLINK, NLM_F_CREATE | NLM_F_EXCL);
  request.info().ifi_flags = IFF_UP;
  request.info().ifi_change = IFF_UP;
  request.add(IFLA_IFNAME, iface.c_str(), iface.size() + 1);
  const std::uint32_t m = static_cast<std::uint32_t>(mtu);
  request.add(IFLA_MTU, &m, sizeof m);
  const std::size_t linkinfo = request.add(IFLA_LINKINFO, nullptr, 0);
  request.add(IFLA_INFO_KIND, "vcan", 5);
  request.end_nest(linkinfo);
  return talk(request, "create " + iface);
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
  int err = create(iface, mtu);
  if (err == EEXIST) {
    if (!is_can(iface))
      throw VcanError(
          fmt::format("create {}: an interface of that name exists and is not CAN", iface));
    // Already as wanted: leave it alone, so sockets other processes opened on it stay usable.
    err = current_mtu_if_up(iface) == mtu ? 0 : configure(iface, mtu);
  }
  if (err != 0) throw VcanError(explain(err, iface, "create"));
}

bool vcan_down(const std::string& iface) {
  check_name(iface);
  if (::if_nametoindex(iface.c_str()) == 0) return false;
  if (!is_can(iface))
    throw VcanError(fmt::format("remove {}: not a CAN interface, left alone", iface));
  LinkRequest request(RTM_DELLINK, 0);
  request.add(IFLA_IFNAME, iface.c_str(), iface.size() + 1);
  const int err = talk(request, "remove " + iface);
  if (err == ENODEV) return false;
  if (err != 0) throw VcanError(explain(err, iface, "remove"));
  return true;
}

bool vcan_supported() {
  const std::string probe = fmt::format("ncsprobe{}", ::getpid() % 100000);
  if (create(probe, kCanMtu) != 0) return false;
  LinkRequest request(RTM_DELLINK, 0);
  request.add(IFLA_IFNAME, probe.c_str(), probe.size() + 1);
  talk(request, "remove " + probe);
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
