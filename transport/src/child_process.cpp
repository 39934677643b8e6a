// ChildProcess: fork, then in the child only async-signal-safe calls on what the parent
// prepared (argv, envp, descriptors), so a multi-threaded parent can spawn safely.
#include "ncs/transport/child_process.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <linux/close_range.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <utility>

extern char** environ;

namespace ncs::transport {

bool ExitStatus::exited() const noexcept { return WIFEXITED(raw); }
int ExitStatus::exit_code() const noexcept { return WEXITSTATUS(raw); }
bool ExitStatus::signaled() const noexcept { return WIFSIGNALED(raw); }
int ExitStatus::signal() const noexcept { return WTERMSIG(raw); }

std::string ExitStatus::describe() const {
  if (signaled()) return fmt::format("signal {}", signal());
  if (exited()) return fmt::format("exit code {}", exit_code());
  return "unknown status";
}

namespace {

// What the child writes to the exec-status pipe when it cannot exec: {step, errno}.
enum : int { kFailedSetns = 1, kFailedExec = 2 };

std::vector<char*> pointers(std::vector<std::string>& strings) {
  std::vector<char*> out;
  out.reserve(strings.size() + 1);
  for (auto& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

// The parent's end and the child's end of one output.
struct Redirect {
  FileDescriptor parent_end, child_end;
};

Redirect prepare(ChildOutput to, const char* stream, const std::string& name) {
  Redirect r;
  if (to == ChildOutput::kPipe) {
    std::array<int, 2> ends{};
    check_syscall(::pipe2(ends.data(), O_CLOEXEC), fmt::format("pipe2({} of {})", stream, name));
    r.parent_end.reset(ends[0]);
    r.child_end.reset(ends[1]);
  } else if (to == ChildOutput::kNull) {
    r.child_end.reset(check_syscall(::open("/dev/null", O_WRONLY | O_CLOEXEC),
                                    fmt::format("open(/dev/null for {} of {})", stream, name)));
  }
  return r;
}

// Every descriptor from `first` up close-on-exec. A parent's LCM ports are ~230 descriptors
// (a socket and pipes per port) that liblcm opens without O_CLOEXEC: inherited, they pushed
// each node past 256 open files, and growing a multi-threaded process's descriptor table
// waits for an RCU grace period (a 10.6 ms pipe2 under strace) on the first sample it published.
// Before Linux 5.11 (no CLOSE_RANGE_CLOEXEC): one fcntl per descriptor below `limit`.
void close_on_exec_from(int first, int limit) {
  if (::syscall(SYS_close_range, static_cast<unsigned>(first), ~0U, CLOSE_RANGE_CLOEXEC) == 0)
    return;
  for (int fd = first; fd < limit; ++fd) ::fcntl(fd, F_SETFD, FD_CLOEXEC);
}

// The fallback's bound, read in the parent (getrlimit is not async-signal-safe): the soft
// limit, capped, as a container's can be 10^9.
int descriptor_limit() {
  constexpr rlim_t kCap = 1 << 16;
  rlimit limit{};
  if (::getrlimit(RLIMIT_NOFILE, &limit) != 0) return static_cast<int>(kCap);
  return static_cast<int>(std::min(limit.rlim_cur, kCap));
}

// Runs in the child after fork: no allocation, no locks, no return.
[[noreturn]] void exec_child(const ChildOptions& o, char* const* argv, char* const* envp,
                             int out_fd, int err_fd, int status_fd, pid_t parent, int fd_limit) {
  // dup2 onto itself keeps close-on-exec: a parent with stdout closed may get a pipe there.
  if (out_fd == STDOUT_FILENO) ::fcntl(out_fd, F_SETFD, 0);
  if (out_fd >= 0 && out_fd != STDOUT_FILENO) ::dup2(out_fd, STDOUT_FILENO);
  if (err_fd == STDERR_FILENO) ::fcntl(err_fd, F_SETFD, 0);
  if (err_fd >= 0 && err_fd != STDERR_FILENO) ::dup2(err_fd, STDERR_FILENO);
  close_on_exec_from(3, fd_limit);  // what a library opened without O_CLOEXEC (liblcm's)
  for (const int fd : o.inherited_fds) ::fcntl(fd, F_SETFD, 0);  // open across exec
  sigset_t none;
  ::sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  for (int sig = 1; sig < NSIG; ++sig) ::sigaction(sig, &dfl, nullptr);  // KILL/STOP: EINVAL
  if (o.own_process_group) ::setpgid(0, 0);
  if (o.parent_death_signal != 0) {
    ::prctl(PR_SET_PDEATHSIG, o.parent_death_signal);
    if (::getppid() != parent) ::_exit(127);  // the parent died before prctl took effect
  }
  std::array<int, 2> failure{0, 0};
  if (o.network_namespace >= 0 && ::setns(o.network_namespace, CLONE_NEWNET) != 0) {
    failure = {kFailedSetns, errno};
  } else {
    if (o.search_path)
      ::execvpe(argv[0], argv, envp);
    else
      ::execve(argv[0], argv, envp);
    failure = {kFailedExec, errno};
  }
  [[maybe_unused]] const ssize_t n = ::write(status_fd, failure.data(), sizeof failure);
  ::_exit(127);
}

int wait_raw(pid_t pid, int flags) {
  int raw = 0;
  pid_t r;
  do {
    r = ::waitpid(pid, &raw, flags);
  } while (r < 0 && errno == EINTR);
  return r == pid ? raw : -1;
}

}  // namespace

ChildProcess::ChildProcess(ChildOptions o) {
  if (o.argv.empty()) throw std::invalid_argument("ChildProcess: empty argv");
  name_ = o.name.empty() ? o.argv.front() : o.name;
  auto argv = pointers(o.argv);
  std::vector<char*> envp;
  if (o.environment) envp = pointers(*o.environment);
  char* const* env = o.environment ? envp.data() : environ;

  Redirect out = prepare(o.stdout_to, "stdout", name_);
  Redirect err = prepare(o.stderr_to, "stderr", name_);
  std::array<int, 2> status_ends{};
  check_syscall(::pipe2(status_ends.data(), O_CLOEXEC), "pipe2(exec status of " + name_ + ")");
  FileDescriptor status_r(status_ends[0]), status_w(status_ends[1]);

  const pid_t parent = ::getpid();
  const int fd_limit = descriptor_limit();
  const pid_t pid = ::fork();
  if (pid < 0) throw_errno(errno, "fork(" + name_ + ")");
  if (pid == 0)
    exec_child(o, argv.data(), env, out.child_end.get(), err.child_end.get(), status_w.get(),
               parent, fd_limit);
  pid_ = pid;
  out.child_end.reset();
  err.child_end.reset();
  status_w.reset();

  std::array<int, 2> failure{0, 0};
  ssize_t n;
  do {
    n = ::read(status_r.get(), failure.data(), sizeof failure);  // EOF: exec succeeded
  } while (n < 0 && errno == EINTR);
  if (n != 0) {
    const int read_errno = errno;
    kill_and_reap();
    if (n < 0) throw_errno(read_errno, "read(exec status of " + name_ + ")");
    if (failure[0] == kFailedSetns)
      throw SpawnError(SpawnError::Step::kSetns, failure[1],
                       "setns(" + name_ + " into its network namespace)");
    throw SpawnError(SpawnError::Step::kExec, failure[1],
                     fmt::format("cannot start {} ({})", name_, o.argv.front()));
  }

  const int fd = static_cast<int>(::syscall(SYS_pidfd_open, pid_, 0));
  if (fd < 0) {
    const int e = errno;
    kill_and_reap();
    throw_errno(e, "pidfd_open(" + name_ + ")");
  }
  pidfd_.reset(fd);
  stdout_ = std::move(out.parent_end);
  stderr_ = std::move(err.parent_end);
}

ChildProcess::~ChildProcess() { kill_and_reap(); }

ChildProcess::ChildProcess(ChildProcess&& other) noexcept
    : name_(std::move(other.name_)),
      pid_(std::exchange(other.pid_, -1)),
      pidfd_(std::move(other.pidfd_)),
      stdout_(std::move(other.stdout_)),
      stderr_(std::move(other.stderr_)),
      status_(std::exchange(other.status_, std::nullopt)) {}

ChildProcess& ChildProcess::operator=(ChildProcess&& other) noexcept {
  if (this != &other) {
    kill_and_reap();
    name_ = std::move(other.name_);
    pid_ = std::exchange(other.pid_, -1);
    pidfd_ = std::move(other.pidfd_);
    stdout_ = std::move(other.stdout_);
    stderr_ = std::move(other.stderr_);
    status_ = std::exchange(other.status_, std::nullopt);
  }
  return *this;
}

void ChildProcess::reap(int raw) {
  status_ = ExitStatus{raw};
  pid_ = -1;
  pidfd_.reset();
}

std::optional<ExitStatus> ChildProcess::try_wait() {
  if (pid_ <= 0) return status_;
  int raw = 0;
  pid_t r;
  do {
    r = ::waitpid(pid_, &raw, WNOHANG);
  } while (r < 0 && errno == EINTR);
  if (r < 0) throw_errno(errno, "waitpid(" + name_ + ")");
  if (r == 0) return std::nullopt;
  reap(raw);
  return status_;
}

ExitStatus ChildProcess::wait() {
  if (pid_ <= 0) return status_.value_or(ExitStatus{});
  int raw = 0;
  while (::waitpid(pid_, &raw, 0) < 0)
    if (errno != EINTR) throw_errno(errno, "waitpid(" + name_ + ")");
  reap(raw);
  return *status_;
}

void ChildProcess::signal(int sig) {
  if (pid_ <= 0) return;
  if (pidfd_.valid()) {
    // ESRCH: it has exited and waits to be reaped; nothing to signal.
    if (::syscall(SYS_pidfd_send_signal, pidfd_.get(), sig, nullptr, 0) < 0 && errno != ESRCH)
      throw_errno(errno, fmt::format("pidfd_send_signal({}, signal {})", name_, sig));
    return;
  }
  check_syscall(::kill(pid_, sig), fmt::format("kill({}, signal {})", name_, sig));
}

ExitStatus ChildProcess::kill_and_wait(int sig) {
  signal(sig);
  return wait();
}

void ChildProcess::kill_and_reap() noexcept {
  if (pid_ <= 0) return;
  if (pidfd_.valid())
    ::syscall(SYS_pidfd_send_signal, pidfd_.get(), SIGKILL, nullptr, 0);
  else
    ::kill(pid_, SIGKILL);
  reap(wait_raw(pid_, 0));
}

ChildResult run_child(ChildOptions options) {
  options.stdout_to = ChildOutput::kPipe;
  options.stderr_to = ChildOutput::kPipe;
  ChildProcess child(std::move(options));
  ChildResult result;
  // Both pipes at once, so a child filling one while we block on the other cannot hang.
  std::array<pollfd, 2> fds{pollfd{child.stdout_pipe().get(), POLLIN, 0},
                            pollfd{child.stderr_pipe().get(), POLLIN, 0}};
  std::array<std::string*, 2> sinks{&result.out, &result.err};
  int open_pipes = 2;
  while (open_pipes > 0) {
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      throw_errno(errno, "poll(output of " + child.name() + ")");
    }
    for (std::size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].fd < 0 || fds[i].revents == 0) continue;
      char chunk[4096];
      const ssize_t n = ::read(fds[i].fd, chunk, sizeof chunk);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw_errno(errno, "read(output of " + child.name() + ")");
      if (n == 0) {
        fds[i].fd = -1;
        --open_pipes;
      } else {
        sinks[i]->append(chunk, static_cast<std::size_t>(n));
      }
    }
  }
  result.status = child.wait();
  return result;
}

}  // namespace ncs::transport
