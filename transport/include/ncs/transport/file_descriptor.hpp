// RAII owner of a POSIX file descriptor, and syscall result checks that throw with context.
#pragma once

#include <sys/types.h>

#include <string_view>
#include <utility>

namespace ncs::transport {

/// Owns one file descriptor; move-only, closes it on destruction. -1 means empty.
class FileDescriptor {
 public:
  FileDescriptor() noexcept = default;
  explicit FileDescriptor(int fd) noexcept : fd_(fd) {}
  FileDescriptor(FileDescriptor&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  FileDescriptor& operator=(FileDescriptor&& other) noexcept {
    if (this != &other) reset(std::exchange(other.fd_, -1));
    return *this;
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() { reset(); }

  [[nodiscard]] int get() const noexcept { return fd_; }
  [[nodiscard]] bool valid() const noexcept { return fd_ >= 0; }
  explicit operator bool() const noexcept { return valid(); }

  /// Gives up ownership without closing.
  [[nodiscard]] int release() noexcept { return std::exchange(fd_, -1); }
  /// Closes the current descriptor (if any) and takes `fd`.
  void reset(int fd = -1) noexcept;

 private:
  int fd_ = -1;
};

/// Returns `ret` unless it is negative; then throws std::system_error(errno, generic_category,
/// what), so the message names the call and its purpose, e.g. "timerfd_settime(plant timer)".
int check_syscall(int ret, std::string_view what);
ssize_t check_syscall(ssize_t ret, std::string_view what);

/// Throws std::system_error for `err` (an errno value) with `what` as context.
[[noreturn]] void throw_errno(int err, std::string_view what);

}  // namespace ncs::transport
