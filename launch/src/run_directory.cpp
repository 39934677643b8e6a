#include "ncs/launch/run_directory.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <stdio.h>  // renameat2
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

namespace ncs {

namespace fs = std::filesystem;

namespace {

// Written out when this much is buffered; the event log also flushes on a timer.
constexpr std::size_t kFlushBytes = 64 * 1024;

[[noreturn]] void io_error(const std::string& what, int err) {
  throw RunDirectoryError(fmt::format("{}: {}", what, std::strerror(err)), false);
}
[[noreturn]] void refuse(const std::string& what) { throw RunDirectoryError(what, true); }

bool is_empty_directory(const fs::path& p) {
  std::error_code ec;
  return fs::is_empty(p, ec) && !ec;
}

}  // namespace

// RunFile ----------------------------------------------------------------------------------

RunFile::RunFile(int dir_fd, std::string path_for_messages, const std::string& name)
    : path_(std::move(path_for_messages)) {
  fd_ = ::openat(dir_fd, name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd_ < 0) io_error("cannot create " + path_, errno);
  buffer_.reserve(kFlushBytes);
}

RunFile::RunFile(int adopted_fd, std::string path_for_messages)
    : fd_(adopted_fd), path_(std::move(path_for_messages)) {
  buffer_.reserve(kFlushBytes);
}

RunFile::~RunFile() {
  if (fd_ >= 0) {
    (void)write_out(buffer_.data(), buffer_.size());  // best effort; close() reports errors
    ::close(fd_);
  }
}

bool RunFile::write_out(const char* data, std::size_t size) {
  if (errno_ != 0) return false;
  while (size > 0) {
    const ssize_t n = ::write(fd_, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      errno_ = n < 0 ? errno : ENOSPC;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

void RunFile::fail(const char* what) const {
  io_error(fmt::format("{} {} failed", what, path_), errno_);
}

void RunFile::write(std::string_view bytes) {
  if (errno_ != 0) fail("writing");
  buffer_.append(bytes);
  if (buffer_.size() >= kFlushBytes) flush();
}

void RunFile::flush() {
  if (!write_out(buffer_.data(), buffer_.size())) fail("writing");
  buffer_.clear();
}

void RunFile::close() {
  if (fd_ < 0) return;
  flush();
  // Devices and some file systems cannot sync; for them the write(2)s are what counts.
  if (::fsync(fd_) != 0 && errno != EINVAL && errno != EROFS) {
    errno_ = errno;
    fail("syncing");
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0 && errno != EINTR) {
    errno_ = errno;
    fail("closing");
  }
}

RunFile::Buffer::int_type RunFile::Buffer::overflow(int_type c) {
  if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
  const char ch = traits_type::to_char_type(c);
  return xsputn(&ch, 1) == 1 ? c : traits_type::eof();
}

std::streamsize RunFile::Buffer::xsputn(const char* s, std::streamsize n) {
  if (file_.errno_ != 0) return 0;
  file_.buffer_.append(s, static_cast<std::size_t>(n));
  if (file_.buffer_.size() >= kFlushBytes) {
    if (!file_.write_out(file_.buffer_.data(), file_.buffer_.size())) return 0;
    file_.buffer_.clear();
  }
  return n;
}

int RunFile::Buffer::sync() {
  if (!file_.write_out(file_.buffer_.data(), file_.buffer_.size())) return -1;
  file_.buffer_.clear();
  return 0;
}

// RunDirectory -----------------------------------------------------------------------------

const std::vector<std::string>& RunDirectory::run_file_names() {
  static const std::vector<std::string> names = {"summary.json", "timeseries.csv", "events.lcmlog",
                                                 "scenario.toml", "pki"};
  return names;
}

RunDirectory::RunDirectory(const std::string& path, bool force) : path_(path), force_(force) {
  std::string p = path;
  while (p.size() > 1 && p.back() == '/') p.pop_back();
  const fs::path fp(p);
  name_ = fp.filename().string();
  if (name_.empty() || name_ == "." || name_ == ".." || p == "/")
    refuse(
        fmt::format("'{}' names no run directory (give a path ending in a directory name)", path));
  parent_ = fp.has_parent_path() ? fp.parent_path().string() : ".";
  incomplete_name_ = name_ + ".incomplete";
  std::error_code ec;
  fs::create_directories(parent_, ec);
  if (ec) io_error("cannot create " + parent_, ec.value());
  parent_fd_ = ::open(parent_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (parent_fd_ < 0) io_error("cannot open " + parent_, errno);
  try {
    lock();
    struct stat st {};
    if (::fstatat(parent_fd_, name_.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0) {
      if (S_ISLNK(st.st_mode))
        refuse(fmt::format("{} is a symbolic link; a run directory is never reached through one",
                           path));
      if (!S_ISDIR(st.st_mode)) refuse(fmt::format("{} exists and is not a directory", path));
      if (!is_empty_directory(fs::path(parent_) / name_)) {
        if (!force_)
          refuse(
              fmt::format("{} holds an earlier run; give --force to replace it, or another "
                          "--out",
                          path));
        check_replaceable(name_, "an earlier run");
      }
    }
    if (::fstatat(parent_fd_, incomplete_name_.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0) {
      const std::string shown = (fs::path(parent_) / incomplete_name_).string();
      if (!S_ISDIR(st.st_mode)) refuse(fmt::format("{} exists and is not a directory", shown));
      if (!force_)
        refuse(
            fmt::format("{} holds an interrupted run (it never completed); look at it and "
                        "remove it, or give --force",
                        shown));
      check_replaceable(incomplete_name_, "an interrupted run");
      fs::remove_all(fs::path(parent_) / incomplete_name_, ec);
      if (ec) io_error("cannot remove " + shown, ec.value());
    }
    if (::mkdirat(parent_fd_, incomplete_name_.c_str(), 0755) != 0)
      io_error("cannot create " + (fs::path(parent_) / incomplete_name_).string(), errno);
    dir_fd_ = ::openat(parent_fd_, incomplete_name_.c_str(),
                       O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (dir_fd_ < 0) io_error("cannot open " + incomplete_name_, errno);
    incomplete_abs_ = fs::absolute(fs::path(parent_) / incomplete_name_).string();
  } catch (...) {
    unlock();
    ::close(parent_fd_);
    throw;
  }
}

RunDirectory::~RunDirectory() {
  if (dir_fd_ >= 0) ::close(dir_fd_);
  unlock();
  if (parent_fd_ >= 0) ::close(parent_fd_);
}

void RunDirectory::check_replaceable(const std::string& name, const char* what) const {
  const auto& allowed = run_file_names();
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(parent_) / name, ec)) {
    const std::string file = entry.path().filename().string();
    if (std::find(allowed.begin(), allowed.end(), file) == allowed.end())
      refuse(
          fmt::format("{} holds '{}', which no run writes: not replacing it as {}, even with "
                      "--force",
                      (fs::path(parent_) / name).string(), file, what));
  }
  if (ec) io_error("cannot list " + (fs::path(parent_) / name).string(), ec.value());
}

void RunDirectory::lock() {
  const std::string lock_name = "." + name_ + ".lock";
  const std::string shown = (fs::path(parent_) / lock_name).string();
  // The lock file is removed on release; one replaced between open and flock is retried.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd =
        ::openat(parent_fd_, lock_name.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd < 0) {
      if (errno == ELOOP) refuse(shown + " is a symbolic link");
      io_error("cannot create " + shown, errno);
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      ::close(fd);
      if (err == EWOULDBLOCK)
        refuse(fmt::format("another run is writing {} (it holds the lock {})", path_, shown));
      io_error("cannot lock " + shown, err);
    }
    struct stat held {
    }, named{};
    if (::fstat(fd, &held) == 0 &&
        ::fstatat(parent_fd_, lock_name.c_str(), &named, AT_SYMLINK_NOFOLLOW) == 0 &&
        held.st_dev == named.st_dev && held.st_ino == named.st_ino) {
      lock_fd_ = fd;
      return;
    }
    ::close(fd);
  }
  refuse("cannot hold the lock " + shown + ": it keeps being replaced");
}

void RunDirectory::unlock() noexcept {
  if (lock_fd_ < 0) return;
  ::unlinkat(parent_fd_, ("." + name_ + ".lock").c_str(), 0);
  ::close(lock_fd_);
  lock_fd_ = -1;
}

std::unique_ptr<RunFile> RunDirectory::create(const std::string& name) const {
  return std::make_unique<RunFile>(dir_fd_, (fs::path(incomplete_abs_) / name).string(), name);
}

void RunDirectory::commit() {
  if (committed_) return;
  if (::fsync(dir_fd_) != 0) io_error("cannot sync " + incomplete_abs_, errno);
  struct stat st {};
  const bool earlier = ::fstatat(parent_fd_, name_.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0;
  if (earlier && !S_ISDIR(st.st_mode))
    refuse(fmt::format("{} appeared during the run and is not a directory; the run is in {}", path_,
                       incomplete_abs_));
  if (earlier && force_ && !is_empty_directory(fs::path(parent_) / name_)) {
    // Swap in one step, so the path never lacks a complete run, then drop the old one.
    if (::renameat2(parent_fd_, incomplete_name_.c_str(), parent_fd_, name_.c_str(),
                    RENAME_EXCHANGE) != 0)
      io_error(fmt::format("cannot move {} into place", incomplete_abs_), errno);
    std::error_code ec;
    fs::remove_all(fs::path(parent_) / incomplete_name_, ec);
    if (ec) io_error("cannot remove the replaced run in " + incomplete_abs_, ec.value());
  } else if (::renameat(parent_fd_, incomplete_name_.c_str(), parent_fd_, name_.c_str()) != 0) {
    io_error(fmt::format("cannot move {} into place", incomplete_abs_), errno);
  }
  if (::fsync(parent_fd_) != 0) io_error("cannot sync " + parent_, errno);
  committed_ = true;
}

}  // namespace ncs
