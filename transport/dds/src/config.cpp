#include "ncs/dds/config.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace ncs::dds {

namespace {

struct InterfaceInfo {
  unsigned flags = 0;
  std::string ipv4;  // empty when it has none
};

InterfaceInfo interface_info(const std::string& name) {
  if (name.empty() || name.size() >= IFNAMSIZ)
    throw std::runtime_error(fmt::format("DDS interface '{}': not a valid interface name", name));
  const int sock = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (sock < 0)
    throw std::runtime_error(
        fmt::format("DDS interface {}: socket(): {}", name, std::strerror(errno)));
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, name.c_str(), name.size());
  InterfaceInfo info;
  if (::ioctl(sock, SIOCGIFFLAGS, &ifr) != 0) {
    const int e = errno;
    ::close(sock);
    throw std::runtime_error(
        fmt::format("DDS interface {}: {} (SIOCGIFFLAGS)", name,
                    e == ENODEV ? "no such interface here" : std::strerror(e)));
  }
  info.flags = static_cast<unsigned short>(ifr.ifr_flags);
  if (::ioctl(sock, SIOCGIFADDR, &ifr) == 0) {
    char buf[INET_ADDRSTRLEN] = {};
    const auto* sin = reinterpret_cast<const sockaddr_in*>(&ifr.ifr_addr);
    if (::inet_ntop(AF_INET, &sin->sin_addr, buf, sizeof buf) != nullptr) info.ipv4 = buf;
  }
  ::close(sock);
  return info;
}

std::uint32_t parse_ipv4(const std::string& text, const char* what) {
  in_addr a{};
  if (::inet_pton(AF_INET, text.c_str(), &a) != 1)
    throw std::runtime_error(fmt::format("{} '{}': not an IPv4 address", what, text));
  return ntohl(a.s_addr);
}

bool is_loopback(std::uint32_t a) { return (a >> 24) == 127; }
bool is_private(std::uint32_t a) {
  return (a >> 24) == 10 || (a >> 20) == ((172u << 4) | 1u) || (a >> 16) == ((192u << 8) | 168u);
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    if (b == std::string::npos) continue;
    out.push_back(item.substr(b, e - b + 1));
  }
  return out;
}

// XML attribute/text escaping; interface names and addresses are validated already, this
// only keeps a hostile value from changing the document's structure.
std::string xml_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

NetworkConfig network_for_interface(const std::string& interface, std::vector<std::string> peers) {
  const InterfaceInfo info = interface_info(interface);
  if ((info.flags & IFF_UP) == 0)
    throw std::runtime_error(fmt::format("DDS interface {}: is down", interface));
  NetworkConfig net;
  net.interface = interface;
  net.multicast = (info.flags & IFF_MULTICAST) != 0 && peers.empty();
  net.peers = std::move(peers);
  if (!net.multicast && net.peers.empty()) {
    if (info.ipv4.empty())
      throw std::runtime_error(fmt::format(
          "DDS interface {}: no multicast and no IPv4 address to discover peers on; set {}",
          interface, kPeersEnv));
    net.peers.push_back(info.ipv4);  // the processes of this host find each other
  }
  validate(net);
  return net;
}

NetworkConfig network_from_environment() {
  const char* itf = std::getenv(kInterfaceEnv);
  const char* peers = std::getenv(kPeersEnv);
  return network_for_interface(itf != nullptr && *itf != '\0' ? itf : "lo",
                               peers != nullptr ? split_list(peers) : std::vector<std::string>{});
}

bool in_private_network_namespace() {
  struct stat self {
  }, init{};
  if (::stat("/proc/self/ns/net", &self) == 0 && ::stat("/proc/1/ns/net", &init) == 0)
    return self.st_ino != init.st_ino || self.st_dev != init.st_dev;
  // PID 1's namespace is not visible (a container without ptrace rights on it): judge by
  // what this namespace can reach. Private means no default route and no interface with an
  // address other than loopback or private ones, so nothing here is routed off the host.
  std::ifstream routes("/proc/net/route");
  if (!routes) return false;
  std::string line;
  std::getline(routes, line);  // header
  while (std::getline(routes, line)) {
    std::istringstream fields(line);
    std::string itf, destination;
    fields >> itf >> destination;
    if (destination == "00000000") return false;
  }
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return false;
  bool only_local = true;
  for (const ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
    const auto* sin = reinterpret_cast<const sockaddr_in*>(a->ifa_addr);
    const std::uint32_t addr = ntohl(sin->sin_addr.s_addr);
    if (!is_loopback(addr) && !is_private(addr)) only_local = false;
  }
  ::freeifaddrs(list);
  return only_local;
}

void validate(const NetworkConfig& net) {
  const bool isolated = in_private_network_namespace();
  const InterfaceInfo info = interface_info(net.interface);
  if (!isolated && (info.flags & IFF_LOOPBACK) == 0) {
    throw std::runtime_error(
        fmt::format("DDS interface {}: refusing a non-loopback interface outside a private network "
                    "namespace (run inside `ncs run`, a test namespace or unshare -n)",
                    net.interface));
  }
  if (net.max_participants < 1 || net.max_participants > 120)
    throw std::runtime_error(
        fmt::format("DDS max_participants {}: must be in 1..120", net.max_participants));
  for (const auto& peer : net.peers) {
    const std::uint32_t a = parse_ipv4(peer, "DDS peer");
    if (!is_loopback(a) && !(isolated && is_private(a))) {
      throw std::runtime_error(
          fmt::format("DDS peer {}: {}", peer,
                      isolated ? "only loopback or private (10/8, 172.16/12, 192.168/16) addresses"
                               : "only loopback addresses outside a private network namespace"));
    }
  }
}

std::string cyclone_config_xml(const NetworkConfig& net) {
  validate(net);
  std::string xml;
  xml += "<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain id=\"any\">";
  xml += "<General><Interfaces>";
  xml += fmt::format("<NetworkInterface name=\"{}\" multicast=\"{}\"/>", xml_escape(net.interface),
                     net.multicast ? "true" : "false");
  xml += "</Interfaces>";
  xml += fmt::format("<AllowMulticast>{}</AllowMulticast>", net.multicast ? "true" : "false");
  // Nothing is routed: every peer is on the interface's own link.
  xml += "<DontRoute>true</DontRoute>";
  xml += "</General><Discovery>";
  if (net.multicast) {
    xml += "<ParticipantIndex>none</ParticipantIndex>";
  } else {
    xml += "<ParticipantIndex>auto</ParticipantIndex>";
    xml += fmt::format("<MaxAutoParticipantIndex>{}</MaxAutoParticipantIndex>",
                       net.max_participants - 1);
  }
  if (!net.peers.empty()) {
    xml += "<Peers>";
    for (const auto& p : net.peers) xml += fmt::format("<Peer address=\"{}\"/>", xml_escape(p));
    xml += "</Peers>";
  }
  xml += "</Discovery>";
  xml += "<Tracing><Verbosity>warning</Verbosity><OutputFile>stderr</OutputFile></Tracing>";
  xml += "</Domain></CycloneDDS>";
  return xml;
}

}  // namespace ncs::dds
