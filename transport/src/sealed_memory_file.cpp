#include "ncs/transport/sealed_memory_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace ncs::transport {

namespace {
constexpr int kSeals = F_SEAL_WRITE | F_SEAL_GROW | F_SEAL_SHRINK | F_SEAL_SEAL;
}

FileDescriptor sealed_memory_file(std::string_view name, std::string_view bytes) {
  const std::string label(name);
  FileDescriptor fd(check_syscall(::memfd_create(label.c_str(), MFD_CLOEXEC | MFD_ALLOW_SEALING),
                                  "memfd_create(" + label + ")"));
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    check_syscall(n, "write(" + label + ")");
    done += static_cast<std::size_t>(n);
  }
  check_syscall(::fcntl(fd.get(), F_ADD_SEALS, kSeals), "fcntl(F_ADD_SEALS, " + label + ")");
  return fd;
}

std::string read_sealed_memory_file(int fd, std::size_t max_bytes, std::string_view what) {
  const int seals = ::fcntl(fd, F_GET_SEALS);
  if (seals < 0)
    throw std::runtime_error(fmt::format("{} (descriptor {}): not a sealed memory file: {}", what,
                                         fd, std::strerror(errno)));
  if ((seals & kSeals) != kSeals)
    throw std::runtime_error(fmt::format(
        "{} (descriptor {}): not sealed against writing, growing and shrinking", what, fd));
  struct stat st {};
  check_syscall(::fstat(fd, &st), fmt::format("fstat({})", what));
  if (st.st_size < 0 || static_cast<std::size_t>(st.st_size) > max_bytes)
    throw std::runtime_error(fmt::format("{} (descriptor {}): {} bytes, more than the {} allowed",
                                         what, fd, st.st_size, max_bytes));
  std::string out(static_cast<std::size_t>(st.st_size), '\0');
  for (std::size_t done = 0; done < out.size();) {
    const ssize_t n = ::pread(fd, out.data() + done, out.size() - done, static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    check_syscall(n, fmt::format("pread({})", what));
    if (n == 0) throw std::runtime_error(fmt::format("{}: shorter than its size", what));
    done += static_cast<std::size_t>(n);
  }
  return out;
}

}  // namespace ncs::transport
