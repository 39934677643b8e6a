// enter_private_network_namespace: unshare, lo up with multicast (ioctl), route (rtnetlink).
#include "ncs/transport/netns.hpp"

#include <arpa/inet.h>
#include <dirent.h>
#include <fmt/format.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

#include "ncs/transport/file_descriptor.hpp"

namespace ncs::transport {

namespace {

constexpr const char* kNeedsRoot = "needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN)";

std::string step(const char* what) { return fmt::format("{}; {}", what, kNeedsRoot); }

int count_threads() {
  DIR* dir = ::opendir("/proc/self/task");
  if (dir == nullptr) return -1;
  int n = 0;
  while (const dirent* e = ::readdir(dir))
    if (e->d_name[0] != '.') ++n;
  ::closedir(dir);
  return n;
}

void bring_lo_up_with_multicast() {
  const FileDescriptor sock(check_syscall(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0),
                                          "socket(AF_INET) for lo flags"));
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  check_syscall(::ioctl(sock.get(), SIOCGIFFLAGS, &ifr), step("ioctl(SIOCGIFFLAGS, lo)"));
  ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP | IFF_MULTICAST);
  check_syscall(::ioctl(sock.get(), SIOCSIFFLAGS, &ifr),
                step("ioctl(SIOCSIFFLAGS, lo up multicast)"));
}

// Same as `ip route add 224.0.0.0/4 dev lo`, without depending on iproute2 at run time.
void route_multicast_to_lo() {
  const unsigned lo_index = ::if_nametoindex("lo");
  if (lo_index == 0) check_syscall(-1, "if_nametoindex(lo)");

  const FileDescriptor sock(check_syscall(
      ::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE), "socket(NETLINK_ROUTE)"));

  struct {
    nlmsghdr header;
    rtmsg route;
    char attributes[64];
  } request{};
  request.header.nlmsg_len = NLMSG_LENGTH(sizeof(rtmsg));
  request.header.nlmsg_type = RTM_NEWROUTE;
  request.header.nlmsg_flags = NLM_F_REQUEST | NLM_F_ACK | NLM_F_CREATE | NLM_F_EXCL;
  request.header.nlmsg_seq = 1;
  request.route.rtm_family = AF_INET;
  request.route.rtm_dst_len = 4;
  request.route.rtm_table = RT_TABLE_MAIN;
  request.route.rtm_protocol = RTPROT_BOOT;
  request.route.rtm_scope = RT_SCOPE_LINK;
  request.route.rtm_type = RTN_UNICAST;

  const auto add_attribute = [&request](unsigned short type, const void* data, std::size_t len) {
    auto* rta = reinterpret_cast<rtattr*>(reinterpret_cast<char*>(&request.header) +
                                          NLMSG_ALIGN(request.header.nlmsg_len));
    rta->rta_type = type;
    rta->rta_len = static_cast<unsigned short>(RTA_LENGTH(len));
    std::memcpy(RTA_DATA(rta), data, len);
    request.header.nlmsg_len = NLMSG_ALIGN(request.header.nlmsg_len) + RTA_ALIGN(rta->rta_len);
  };
  in_addr destination{};
  destination.s_addr = htonl(0xE0000000u);  // 224.0.0.0
  const std::uint32_t oif = lo_index;
  add_attribute(RTA_DST, &destination, sizeof destination);
  add_attribute(RTA_OIF, &oif, sizeof oif);

  sockaddr_nl kernel{};
  kernel.nl_family = AF_NETLINK;
  check_syscall(::sendto(sock.get(), &request, request.header.nlmsg_len, 0,
                         reinterpret_cast<const sockaddr*>(&kernel), sizeof kernel),
                "sendto(rtnetlink RTM_NEWROUTE 224.0.0.0/4 dev lo)");

  alignas(nlmsghdr) char reply[512];
  const ssize_t n = check_syscall(::recv(sock.get(), reply, sizeof reply, 0),
                                  "recv(rtnetlink ack for 224.0.0.0/4 dev lo)");
  const auto* header = reinterpret_cast<const nlmsghdr*>(reply);
  if (!NLMSG_OK(header, static_cast<unsigned>(n)) || header->nlmsg_type != NLMSG_ERROR)
    throw std::runtime_error("rtnetlink: unexpected reply to RTM_NEWROUTE 224.0.0.0/4 dev lo");
  const auto* error = static_cast<const nlmsgerr*>(NLMSG_DATA(header));
  if (error->error != 0)
    throw_errno(-error->error, step("rtnetlink RTM_NEWROUTE 224.0.0.0/4 dev lo"));
}

}  // namespace

void enter_private_network_namespace() {
  if (const int threads = count_threads(); threads != 1)
    throw std::logic_error(fmt::format(
        "enter_private_network_namespace: the process must be single-threaded (has {}); "
        "unshare moves only the calling thread",
        threads));
  check_syscall(::unshare(CLONE_NEWNET), step("unshare(CLONE_NEWNET)"));
  bring_lo_up_with_multicast();
  route_multicast_to_lo();
}

bool can_create_network_namespace() {
  const pid_t child = ::fork();
  if (child < 0) return false;
  if (child == 0) _exit(::unshare(CLONE_NEWNET) == 0 ? 0 : 1);  // async-signal-safe only
  int status = 0;
  while (::waitpid(child, &status, 0) < 0)
    if (errno != EINTR) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace ncs::transport
