// FileDescriptor and the syscall checks.
#include "ncs/transport/file_descriptor.hpp"

#include <unistd.h>

#include <cerrno>
#include <string>
#include <system_error>

namespace ncs::transport {

void FileDescriptor::reset(int fd) noexcept {
  // close() errors cannot be acted on here; the descriptor is gone either way on Linux.
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

void throw_errno(int err, std::string_view what) {
  throw std::system_error(err, std::generic_category(), std::string(what));
}

int check_syscall(int ret, std::string_view what) {
  if (ret < 0) throw_errno(errno, what);
  return ret;
}

ssize_t check_syscall(ssize_t ret, std::string_view what) {
  if (ret < 0) throw_errno(errno, what);
  return ret;
}

}  // namespace ncs::transport
