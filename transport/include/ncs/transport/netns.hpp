// Private network namespace with only a multicast loopback, so LCM traffic never leaves the host.
#pragma once

namespace ncs::transport {

/// Moves the calling process into a fresh network namespace (unshare(CLONE_NEWNET)) in which
/// only lo exists, brings lo up with IFF_UP | IFF_MULTICAST and routes 224.0.0.0/4 to it.
/// Must be called while the process is single-threaded (other threads would stay in the old
/// namespace); throws std::logic_error otherwise. Throws std::system_error naming the failed
/// step; every step needs root (CAP_SYS_ADMIN for unshare, CAP_NET_ADMIN for lo and the route).
void enter_private_network_namespace();

/// Whether enter_private_network_namespace() can succeed here: a forked child tries
/// unshare(CLONE_NEWNET), so containers that deny it are detected as well as non-root.
bool can_create_network_namespace();

}  // namespace ncs::transport
