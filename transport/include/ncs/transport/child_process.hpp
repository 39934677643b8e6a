// A child process: fork/exec with an exec-status report, output pipes, a pidfd, RAII kill+reap.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "ncs/transport/file_descriptor.hpp"

namespace ncs::transport {

/// Where a child's stdout or stderr goes.
enum class ChildOutput {
  kInherit,  ///< the parent's descriptor
  kPipe,     ///< a pipe whose read end the ChildProcess holds
  kNull,     ///< /dev/null
};

struct ChildOptions {
  /// argv[0] is the program: a path, or (with search_path) a name looked up in PATH.
  std::vector<std::string> argv;
  /// "NAME=value" entries; nullopt passes the parent's environment on.
  std::optional<std::vector<std::string>> environment;
  bool search_path = false;
  ChildOutput stdout_to = ChildOutput::kInherit;
  ChildOutput stderr_to = ChildOutput::kInherit;
  /// A network namespace descriptor (/proc/<pid>/ns/net, or a HostNetwork host's): the child
  /// setns(2)s into it between fork and exec. -1 leaves it in ours. Not owned.
  int network_namespace = -1;
  /// setpgid(0, 0), so a terminal's Ctrl-C reaches only the parent, which stops its children.
  bool own_process_group = false;
  /// PR_SET_PDEATHSIG: the signal the child gets when the parent dies; 0 for none.
  int parent_death_signal = 0;
  /// Descriptors the child keeps open under the same numbers: their close-on-exec flag is
  /// cleared in the child only (e.g. a pipe that hands it a secret out of band). Not owned.
  /// Every other descriptor from 3 up is closed at exec, close-on-exec or not.
  std::vector<int> inherited_fds;
  /// Names the child in messages; argv[0] when empty.
  std::string name;
};

/// A child that did not start: which step failed in it (setns or exec) and its errno.
class SpawnError : public std::system_error {
 public:
  enum class Step { kSetns, kExec };
  SpawnError(Step step, int err, const std::string& what)
      : std::system_error(err, std::generic_category(), what), step_(step) {}
  [[nodiscard]] Step step() const noexcept { return step_; }

 private:
  Step step_;
};

/// A wait status as waitpid(2) returns it.
struct ExitStatus {
  int raw = 0;
  [[nodiscard]] bool exited() const noexcept;
  [[nodiscard]] int exit_code() const noexcept;  ///< when exited()
  [[nodiscard]] bool signaled() const noexcept;
  [[nodiscard]] int signal() const noexcept;  ///< when signaled()
  [[nodiscard]] bool success() const noexcept { return exited() && exit_code() == 0; }
  /// "exit code 3", "signal 9"
  [[nodiscard]] std::string describe() const;
};

/// One started child. The constructor returns once exec has succeeded (a close-on-exec pipe
/// reports a failed setns or exec as SpawnError, the child reaped); destruction kills
/// (SIGKILL) and reaps a child still running, so none outlives its owner unwaited.
/// Between fork and exec the child only makes async-signal-safe calls and allocates nothing,
/// so a multi-threaded parent may spawn. It starts with every signal unblocked and at its
/// default action (an EventLoop parent blocks SIGINT/SIGTERM).
class ChildProcess {
 public:
  explicit ChildProcess(ChildOptions options);
  ~ChildProcess();
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// The process id; -1 once reaped.
  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  /// Becomes readable when the child exits (for an EventLoop reader); -1 once reaped.
  [[nodiscard]] int pidfd() const noexcept { return pidfd_.get(); }
  /// The read ends of the output pipes (ChildOutput::kPipe), to read or move out.
  [[nodiscard]] FileDescriptor& stdout_pipe() noexcept { return stdout_; }
  [[nodiscard]] FileDescriptor& stderr_pipe() noexcept { return stderr_; }

  /// Not yet reaped.
  [[nodiscard]] bool running() const noexcept { return pid_ > 0; }
  /// Reaps the child if it has exited (WNOHANG); nullopt while it runs. After a reap, returns
  /// the same status again.
  std::optional<ExitStatus> try_wait();
  /// Blocks until the child exits and reaps it.
  ExitStatus wait();
  /// Sends `sig` through the pidfd (never to a recycled pid); nothing once reaped.
  void signal(int sig);
  /// signal(sig), then wait().
  ExitStatus kill_and_wait(int sig);

 private:
  void reap(int raw);
  void kill_and_reap() noexcept;

  std::string name_;
  pid_t pid_ = -1;
  FileDescriptor pidfd_, stdout_, stderr_;
  std::optional<ExitStatus> status_;
};

/// What a child run to its end printed, and how it ended.
struct ChildResult {
  ExitStatus status;
  std::string out, err;
};

/// Runs a child to its end, collecting its stdout and stderr (both piped, whatever `options`
/// says). Throws SpawnError when it cannot start.
ChildResult run_child(ChildOptions options);

}  // namespace ncs::transport
