// RouteNetlink inside a network namespace this test makes (and that dies with it): links,
// addresses and routes as the kernel reports them back, and errors that name the operation,
// the interface and the kernel's errno. Needs root for the namespace; skipped otherwise.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <thread>

#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/netlink.hpp"

using ncs::transport::FileDescriptor;
using ncs::transport::NetlinkError;
using ncs::transport::RouteNetlink;

namespace {

// A fresh namespace held by its descriptor (made by a helper thread, namespaces being per
// thread); invalid where unshare is denied.
FileDescriptor new_namespace() {
  FileDescriptor ns;
  std::thread([&ns] {
    if (::unshare(CLONE_NEWNET) == 0)
      ns.reset(::open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC));
  }).join();
  return ns;
}

// Runs `body` on a thread inside `ns`, for the checks the kernel answers per namespace.
template <typename Body>
void inside(const FileDescriptor& ns, Body body) {
  std::thread([&] {
    ASSERT_EQ(::setns(ns.get(), CLONE_NEWNET), 0) << std::strerror(errno);
    body();
  }).join();
}

short flags_of(const char* iface) {
  const FileDescriptor sock(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0));
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, iface, IFNAMSIZ - 1);
  return ::ioctl(sock.get(), SIOCGIFFLAGS, &ifr) == 0 ? ifr.ifr_flags : short{-1};
}

int mtu_of(const char* iface) {
  const FileDescriptor sock(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0));
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, iface, IFNAMSIZ - 1);
  return ::ioctl(sock.get(), SIOCGIFMTU, &ifr) == 0 ? ifr.ifr_mtu : -1;
}

std::string ipv4_of(const char* iface) {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return "";
  std::string out;
  for (const ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
    if (std::strcmp(a->ifa_name, iface) != 0) continue;
    const auto* in = reinterpret_cast<const sockaddr_in*>(a->ifa_addr);
    const std::uint32_t v = ntohl(in->sin_addr.s_addr);
    out = std::to_string(v >> 24) + "." + std::to_string((v >> 16) & 0xFF) + "." +
          std::to_string((v >> 8) & 0xFF) + "." + std::to_string(v & 0xFF);
  }
  ::freeifaddrs(list);
  return out;
}

class NetlinkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ns_ = new_namespace();
    if (!ns_.valid()) GTEST_SKIP() << "cannot create a network namespace here (needs root)";
  }
  FileDescriptor ns_;
};

}  // namespace

TEST_F(NetlinkTest, VethAddressAndRouteAsTheKernelReportsThem) {
  RouteNetlink netlink(ns_.get());
  netlink.set_up("lo", true, true);
  // Both ends in the same namespace: the peer "moves" into it.
  netlink.add_veth("ncst0", "ncst1", ns_.get());
  EXPECT_GT(netlink.index_of("ncst0"), 0);
  EXPECT_GT(netlink.index_of("ncst1"), 0);
  EXPECT_EQ(netlink.index_of("nosuch0"), 0);
  netlink.set_up("ncst0", true, true);
  netlink.set_mtu("ncst0", 1400);
  netlink.add_address("ncst0", "10.99.0.1/24");
  netlink.add_route("224.0.0.0/4", "ncst0", false);
  netlink.add_route("224.0.0.0/4", "lo", true);  // replace moves it
  inside(ns_, [] {
    EXPECT_NE(flags_of("lo") & IFF_UP, 0);
    EXPECT_NE(flags_of("ncst0") & IFF_UP, 0);
    EXPECT_NE(flags_of("ncst0") & IFF_MULTICAST, 0);
    EXPECT_EQ(mtu_of("ncst0"), 1400);
    EXPECT_EQ(ipv4_of("ncst0"), "10.99.0.1");
  });
  netlink.set_up("ncst0", false);
  inside(ns_, [] { EXPECT_EQ(flags_of("ncst0") & IFF_UP, 0); });
  netlink.delete_link("ncst0");  // takes its peer with it
  EXPECT_EQ(netlink.index_of("ncst0"), 0);
  EXPECT_EQ(netlink.index_of("ncst1"), 0);
}

TEST_F(NetlinkTest, ErrorsNameTheOperationTheInterfaceAndTheErrno) {
  RouteNetlink netlink(ns_.get());
  try {
    netlink.set_up("nosuch0", true);
    FAIL() << "brought up a missing interface";
  } catch (const NetlinkError& e) {
    EXPECT_EQ(e.code().value(), ENODEV) << e.what();
    EXPECT_NE(std::string(e.what()).find("set nosuch0 up"), std::string::npos) << e.what();
  }
  netlink.set_up("lo", true);
  netlink.add_route("224.0.0.0/4", "lo", false);
  try {
    netlink.add_route("224.0.0.0/4", "lo", false);
    FAIL() << "added the same route twice";
  } catch (const NetlinkError& e) {
    EXPECT_EQ(e.code().value(), EEXIST) << e.what();
    EXPECT_NE(std::string(e.what()).find("add route 224.0.0.0/4 dev lo"), std::string::npos)
        << e.what();
  }
  try {
    netlink.add_address("lo", "not-an-address");
    FAIL() << "accepted a bad address";
  } catch (const NetlinkError& e) {
    EXPECT_NE(std::string(e.what()).find("'not-an-address'"), std::string::npos) << e.what();
  }
  try {
    netlink.add_link("ncsk0", "nosuchkind", 0, false);
    FAIL() << "created a link of an unknown kind";
  } catch (const NetlinkError& e) {
    EXPECT_NE(std::string(e.what()).find("add ncsk0 type nosuchkind"), std::string::npos)
        << e.what();
  }
}
