// `ncs vcan up|down`: creates and removes virtual CAN interfaces over rtnetlink.
#pragma once

#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

namespace ncs {

/// Why an interface could not be made or removed, in words a user can act on.
class VcanError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Creates `iface` as a vcan (or reconfigures an existing vcan), sets its MTU to 72 (CAN FD)
/// or 16 (classic), and brings it up. Throws VcanError when the kernel has no vcan, the caller
/// lacks CAP_NET_ADMIN, or `iface` exists and is not a vcan.
void vcan_up(const std::string& iface, bool fd);
/// Removes `iface` if it is a vcan; returns false when there was no such interface.
bool vcan_down(const std::string& iface);
/// True when this kernel and this user can create a vcan (tries a throwaway one, in the
/// current network namespace).
bool vcan_supported();

struct VcanCommand {
  bool up = true;  ///< false: down
  bool fd = false;
  std::vector<std::string> ifaces;
};
/// Runs the subcommand; returns the exit code (0, or 1 with the reason on `err`).
int run_vcan(const VcanCommand& cmd, std::ostream& out, std::ostream& err);

}  // namespace ncs
