// ChildProcess: output pipes, exit status, a failed exec or setns reported, pidfd wake-up,
// signals reset in the child, kill and reap on destruction.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <string>
#include <thread>

#include "ncs/transport/child_process.hpp"

using ncs::transport::ChildOptions;
using ncs::transport::ChildOutput;
using ncs::transport::ChildProcess;
using ncs::transport::FileDescriptor;
using ncs::transport::run_child;
using ncs::transport::SpawnError;

namespace {

ChildOptions shell(const std::string& script) {
  ChildOptions o;
  o.argv = {"/bin/sh", "-c", script};
  return o;
}

}  // namespace

TEST(ChildProcess, CollectsBothOutputsAndTheExitCode) {
  const auto r = run_child(shell("echo out; echo err >&2; exit 3"));
  EXPECT_EQ(r.out, "out\n");
  EXPECT_EQ(r.err, "err\n");
  ASSERT_TRUE(r.status.exited());
  EXPECT_EQ(r.status.exit_code(), 3);
  EXPECT_FALSE(r.status.success());
  EXPECT_EQ(r.status.describe(), "exit code 3");
}

TEST(ChildProcess, PassesTheGivenEnvironmentOnly) {
  ChildOptions o = shell("echo \"$NCS_CHILD_TEST:${HOME:-unset}\"");
  o.environment = std::vector<std::string>{"NCS_CHILD_TEST=42"};
  EXPECT_EQ(run_child(o).out, "42:unset\n");
}

TEST(ChildProcess, SearchesPathWhenAsked) {
  ChildOptions o;
  o.argv = {"sh", "-c", "echo found"};
  o.search_path = true;
  EXPECT_EQ(run_child(o).out, "found\n");
}

TEST(ChildProcess, AFailedExecIsReportedWithTheNameAndErrno) {
  ChildOptions o;
  o.argv = {"/nonexistent/ncs-nothing"};
  o.name = "ncs-nothing";
  try {
    ChildProcess child(o);
    FAIL() << "started a missing program";
  } catch (const SpawnError& e) {
    EXPECT_EQ(e.step(), SpawnError::Step::kExec);
    EXPECT_EQ(e.code().value(), ENOENT);
    EXPECT_NE(std::string(e.what()).find("ncs-nothing"), std::string::npos) << e.what();
  }
}

TEST(ChildProcess, ASetnsIntoSomethingNotANamespaceIsReported) {
  const FileDescriptor not_a_namespace(::open("/dev/null", O_RDONLY | O_CLOEXEC));
  ASSERT_TRUE(not_a_namespace.valid());
  ChildOptions o = shell("exit 0");
  o.network_namespace = not_a_namespace.get();
  try {
    ChildProcess child(o);
    FAIL() << "setns into /dev/null succeeded";
  } catch (const SpawnError& e) {
    EXPECT_EQ(e.step(), SpawnError::Step::kSetns);
    EXPECT_EQ(e.code().value(), EINVAL);
  }
}

TEST(ChildProcess, EntersTheGivenNetworkNamespace) {
  // A namespace made by a helper thread (net namespaces are per thread) and kept by its fd.
  FileDescriptor ns;
  std::thread([&ns] {
    if (::unshare(CLONE_NEWNET) == 0)
      ns.reset(::open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC));
  }).join();
  if (!ns.valid()) GTEST_SKIP() << "cannot create a network namespace here (needs root)";
  struct stat st {};
  ASSERT_EQ(::fstat(ns.get(), &st), 0);
  ChildOptions o;
  o.argv = {"/bin/readlink", "/proc/self/ns/net"};
  o.network_namespace = ns.get();
  EXPECT_EQ(run_child(o).out, "net:[" + std::to_string(st.st_ino) + "]\n");
}

TEST(ChildProcess, ThePidfdWakesUpOnExitAndTheStatusStays) {
  ChildProcess child(shell("exit 5"));
  pollfd p{child.pidfd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 10'000), 1) << "no pidfd event within 10 s";
  const auto status = child.try_wait();
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->exit_code(), 5);
  EXPECT_FALSE(child.running());
  EXPECT_EQ(child.pidfd(), -1);
  EXPECT_EQ(child.try_wait()->exit_code(), 5);
  EXPECT_EQ(child.wait().exit_code(), 5);
}

TEST(ChildProcess, StartsWithSignalsUnblockedEvenWhenTheParentBlocksThem) {
  sigset_t term, old;
  ::sigemptyset(&term);
  ::sigaddset(&term, SIGTERM);
  ASSERT_EQ(::pthread_sigmask(SIG_BLOCK, &term, &old), 0);
  ChildOptions o;
  o.argv = {"/bin/sleep", "1000"};
  ChildProcess child(o);
  const auto status = child.kill_and_wait(SIGTERM);
  ::pthread_sigmask(SIG_SETMASK, &old, nullptr);
  ASSERT_TRUE(status.signaled()) << status.describe();
  EXPECT_EQ(status.signal(), SIGTERM);
  child.signal(SIGTERM);  // reaped: nothing to signal, no throw
}

TEST(ChildProcess, DestructionKillsAndReaps) {
  pid_t pid = -1;
  {
    ChildOptions o;
    o.argv = {"/bin/sleep", "1000"};
    o.stdout_to = ChildOutput::kNull;
    ChildProcess child(o);
    pid = child.pid();
    ASSERT_GT(pid, 0);
    ASSERT_TRUE(child.running());
  }
  // Reaped, not a zombie: the pid is gone (it cannot have been reused this fast in practice).
  EXPECT_EQ(::kill(pid, 0), -1);
  EXPECT_EQ(errno, ESRCH);
}

TEST(ChildProcess, MovesKeepOwnershipInOnePlace) {
  ChildOptions o;
  o.argv = {"/bin/sleep", "1000"};
  ChildProcess a(o);
  const pid_t pid = a.pid();
  ChildProcess b(std::move(a));
  EXPECT_EQ(b.pid(), pid);
  EXPECT_FALSE(a.running());  // NOLINT(bugprone-use-after-move): checking the moved-from state
  EXPECT_TRUE(b.kill_and_wait(SIGKILL).signaled());
}

TEST(ChildProcess, AnInheritedDescriptorIsOpenInTheChildAndOnlyThere) {
  int ends[2];
  ASSERT_EQ(::pipe2(ends, O_CLOEXEC), 0);
  FileDescriptor read_end(ends[0]), write_end(ends[1]);
  ASSERT_EQ(::write(write_end.get(), "secret", 6), 6);
  write_end.reset();
  const std::string fd = std::to_string(read_end.get());
  auto o = shell("cat /proc/self/fd/" + fd);
  o.inherited_fds = {read_end.get()};
  const auto r = run_child(o);
  EXPECT_TRUE(r.status.success()) << r.err;
  EXPECT_EQ(r.out, "secret");
  // Still close-on-exec in the parent, so a child not given it has no such descriptor.
  EXPECT_EQ(::fcntl(read_end.get(), F_GETFD) & FD_CLOEXEC, FD_CLOEXEC);
  const auto other = run_child(shell("cat /proc/self/fd/" + fd));
  EXPECT_FALSE(other.status.success());
  EXPECT_EQ(other.out, "");
}

// The child reads a descriptor by /proc/self/fd/N: dash's `<&N` takes one digit only.
TEST(ChildProcess, ADescriptorALibraryLeftInheritableStaysInTheParent) {
  // As liblcm opens its sockets and pipes: without O_CLOEXEC. A child given none of them
  // must not hold them (a launcher's LCM ports are ~230 descriptors).
  int ends[2];
  ASSERT_EQ(::pipe(ends), 0);
  FileDescriptor read_end(ends[0]), write_end(ends[1]);
  ASSERT_EQ(::write(write_end.get(), "leaked", 6), 6);
  write_end.reset();
  const std::string fd = std::to_string(read_end.get());
  const auto other = run_child(shell("cat /proc/self/fd/" + fd));
  EXPECT_FALSE(other.status.success());
  EXPECT_EQ(other.out, "");
  // In the parent it is as the library left it, and a child given it reads it.
  EXPECT_EQ(::fcntl(read_end.get(), F_GETFD) & FD_CLOEXEC, 0);
  auto given = shell("cat /proc/self/fd/" + fd);
  given.inherited_fds = {read_end.get()};
  const auto r = run_child(given);
  EXPECT_TRUE(r.status.success()) << r.err;
  EXPECT_EQ(r.out, "leaked");
}
