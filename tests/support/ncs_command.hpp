// Runs the built `ncs` command from a test, the way a user would, and waits for it.
#pragma once

#include <string>
#include <system_error>
#include <vector>

#include "ncs/transport/child_process.hpp"

namespace ncs::test {

inline const std::string& ncs_executable() {
  static const std::string path = std::string(NCS_BINARY_DIR) + "/bin/ncs";
  return path;
}

/// `ncs ARGS...` to completion: its exit code, 128 + signal when killed, -1 when it could
/// not be started.
inline int run_ncs(std::vector<std::string> args) {
  args.insert(args.begin(), ncs_executable());
  transport::ChildOptions options;
  options.argv = std::move(args);
  try {
    transport::ChildProcess child(std::move(options));
    const transport::ExitStatus status = child.wait();
    return status.exited() ? status.exit_code() : 128 + status.signal();
  } catch (const std::system_error&) {
    return -1;
  }
}

}  // namespace ncs::test
