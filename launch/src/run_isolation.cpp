// isolate_network: a private network namespace, as root or through an unprivileged user
// namespace; never the host network.
#include <fcntl.h>
#include <fmt/format.h>
#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

#include "ncs/launch/run.hpp"
#include "ncs/transport/netns.hpp"

namespace ncs {

namespace {

// Writes all of `text` to an existing /proc file in one write(2), as the kernel requires.
// Returns 0 or the errno of the failed step (described in `error`).
int write_proc(const char* path, const std::string& text, std::string& error) {
  const int fd = ::open(path, O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    const int saved = errno;
    error = fmt::format("open({}): {}", path, std::strerror(saved));
    return saved;
  }
  const ssize_t n = ::write(fd, text.data(), text.size());
  const int saved = n < 0 ? errno : EIO;
  ::close(fd);
  if (n != static_cast<ssize_t>(text.size())) {
    error = fmt::format("write({}): {}", path, n < 0 ? std::strerror(saved) : "short write");
    return saved;
  }
  return 0;
}

}  // namespace

const char* describe(NetworkIsolation isolation) {
  switch (isolation) {
    case NetworkIsolation::kNetworkNamespace:
      return "private network namespace (root)";
    case NetworkIsolation::kUserNamespace:
      return "private user + network namespace (unprivileged)";
  }
  return "?";
}

std::string id_map_line(std::uint64_t outside_id) { return fmt::format("0 {} 1\n", outside_id); }

NetworkIsolation isolate_network() {
  std::string root_failure;
  if (::geteuid() == 0 && transport::can_create_network_namespace()) {
    try {
      transport::enter_private_network_namespace();
      return NetworkIsolation::kNetworkNamespace;
    } catch (const std::exception& e) {
      // Either still on the host network or in a fresh namespace without multicast; both are
      // fine to leave through a user namespace below.
      root_failure = e.what();
    }
  } else {
    root_failure = ::geteuid() == 0 ? "unshare(CLONE_NEWNET) is denied here" : "not root";
  }

  const uid_t uid = ::geteuid();
  const gid_t gid = ::getegid();
  const auto refuse = [&root_failure](const std::string& why) {
    return std::runtime_error(fmt::format(
        "cannot isolate the network, refusing to run on the host network: network namespace: "
        "{}; user namespace: {}",
        root_failure, why));
  };
  if (::unshare(CLONE_NEWUSER) != 0)
    throw refuse(fmt::format("unshare(CLONE_NEWUSER): {}", std::strerror(errno)));
  std::string error;
  // setgroups must be denied before an unprivileged process may write gid_map.
  if (const int e = write_proc("/proc/self/setgroups", "deny", error); e != 0 && e != ENOENT)
    throw refuse(error);
  if (write_proc("/proc/self/uid_map", id_map_line(uid), error) != 0) throw refuse(error);
  if (write_proc("/proc/self/gid_map", id_map_line(gid), error) != 0) throw refuse(error);
  try {
    // Root of the new user namespace: CAP_SYS_ADMIN and CAP_NET_ADMIN over the namespaces it
    // creates, so the same steps as for root work.
    transport::enter_private_network_namespace();
  } catch (const std::exception& e) {
    throw refuse(e.what());
  }
  return NetworkIsolation::kUserNamespace;
}

}  // namespace ncs
