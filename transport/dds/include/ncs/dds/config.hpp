// The Cyclone DDS configuration of a run, generated rather than left to Cyclone's defaults:
// one named interface (lo, or a host namespace's veth), multicast only where that interface
// carries it, otherwise unicast discovery through a peers list.
#pragma once

#include <string>
#include <vector>

namespace ncs::dds {

/// Where DDS may send. Never the default interface selection: `interface` is the only one.
struct NetworkConfig {
  std::string interface = "lo";
  /// Multicast discovery and data on `interface`; false: unicast to `peers` only.
  bool multicast = true;
  /// Unicast discovery peers (IPv4 addresses), tried on participant indices 0..max_participants.
  std::vector<std::string> peers;
  /// Participants one host may run on this domain (unicast discovery probes this many ports).
  int max_participants = 16;
};

/// Environment variables a launcher sets for its processes (all optional):
/// NCS_DDS_INTERFACE (default "lo") and NCS_DDS_PEERS ("10.77.0.2,10.77.0.3").
inline constexpr const char* kInterfaceEnv = "NCS_DDS_INTERFACE";
inline constexpr const char* kPeersEnv = "NCS_DDS_PEERS";

/// The configuration for `interface`: multicast when the interface is up with IFF_MULTICAST,
/// otherwise unicast with `peers` (for lo without multicast: 127.0.0.1). Then validate()d.
/// Throws std::runtime_error naming the interface when it does not exist or is down.
NetworkConfig network_for_interface(const std::string& interface,
                                    std::vector<std::string> peers = {});
/// network_for_interface() with NCS_DDS_INTERFACE and NCS_DDS_PEERS.
NetworkConfig network_from_environment();

/// Whether this process sits in a network namespace other than the one of PID 1 (the
/// host's, or the container's). Unknown (unreadable) counts as not private.
bool in_private_network_namespace();

/// Refuses (std::runtime_error, naming the offending value) what could reach beyond the
/// host: outside a private network namespace only a loopback interface and 127.0.0.0/8 peers;
/// inside one, peers must be loopback or private (10/8, 172.16/12, 192.168/16) addresses.
void validate(const NetworkConfig& network);

/// The <CycloneDDS> XML for dds_create_domain(): the interface, multicast or peers, and
/// warnings to stderr. Deterministic (the same input gives the same text).
std::string cyclone_config_xml(const NetworkConfig& network);

}  // namespace ncs::dds
