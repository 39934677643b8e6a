// The launcher's LCM event log, in the format lcm-logger writes (LCM's readers open it),
// through a RunFile: every write checked, handed to the kernel at least every flush().
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "ncs/launch/run_directory.hpp"

namespace ncs {

class EventLogWriter {
 public:
  /// Creates `path` (it must not exist; a symbolic link is not followed).
  explicit EventLogWriter(const std::string& path);
  explicit EventLogWriter(std::unique_ptr<RunFile> file) : file_(std::move(file)) {}

  /// Appends one event (receive time [µs since the epoch]); throws RunDirectoryError.
  void write(std::int64_t timestamp_us, const std::string& channel, const void* data,
             std::size_t size);
  /// Hands what is buffered to the kernel: a SIGKILL after this loses none of it.
  void flush() { file_->flush(); }
  /// flush(), fsync and close; throws RunDirectoryError.
  void close() { file_->close(); }
  std::uint64_t events() const { return events_; }
  const std::string& path() const { return file_->path(); }

 private:
  std::unique_ptr<RunFile> file_;
  std::string record_;
  std::uint64_t events_ = 0;
};

}  // namespace ncs
