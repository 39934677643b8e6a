// Runs the built `ncs` command from a test, the way a user would, and waits for it.
#pragma once

#include <spawn.h>
#include <sys/wait.h>

#include <string>
#include <vector>

extern char** environ;

namespace ncs::test {

inline const std::string& ncs_executable() {
  static const std::string path = std::string(NCS_BINARY_DIR) + "/bin/ncs";
  return path;
}

/// `ncs ARGS...` to completion: its exit code, 128 + signal when killed, -1 when it could
/// not be started.
inline int run_ncs(std::vector<std::string> args) {
  args.insert(args.begin(), ncs_executable());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, ncs_executable().c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    return -1;
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace ncs::test
