// enter_private_network_namespace: unshare, then lo up with multicast and its route (rtnetlink).
#include "ncs/transport/netns.hpp"

#include <dirent.h>
#include <fmt/format.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <stdexcept>
#include <string>

#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/netlink.hpp"

namespace ncs::transport {

namespace {

constexpr const char* kNeedsRoot = "needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN)";

std::string step(const char* what) { return fmt::format("{}; {}", what, kNeedsRoot); }

int count_threads() {
  DIR* dir = ::opendir("/proc/self/task");
  if (dir == nullptr) return -1;
  int n = 0;
  while (const dirent* e = ::readdir(dir))
    if (e->d_name[0] != '.') ++n;
  ::closedir(dir);
  return n;
}

// lo up with multicast and 224.0.0.0/4 routed to it, over rtnetlink; the errors name the step.
void route_multicast_to_lo() {
  try {
    RouteNetlink netlink;
    netlink.set_up("lo", true, true);
    netlink.add_route("224.0.0.0/4", "lo", false);
  } catch (const NetlinkError& e) {
    throw std::runtime_error(step(e.what()));
  }
}

}  // namespace

void enter_private_network_namespace() {
  if (const int threads = count_threads(); threads != 1)
    throw std::logic_error(fmt::format(
        "enter_private_network_namespace: the process must be single-threaded (has {}); "
        "unshare moves only the calling thread",
        threads));
  check_syscall(::unshare(CLONE_NEWNET), step("unshare(CLONE_NEWNET)"));
  route_multicast_to_lo();
}

bool can_create_network_namespace() {
  // A forked child, not a thread: a joined thread may still show in /proc/self/task for a
  // moment, and enter_private_network_namespace() usually follows at once.
  const pid_t child = ::fork();
  if (child < 0) return false;
  if (child == 0) _exit(::unshare(CLONE_NEWNET) == 0 ? 0 : 1);  // async-signal-safe only
  int status = 0;
  while (::waitpid(child, &status, 0) < 0)
    if (errno != EINTR) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace ncs::transport
