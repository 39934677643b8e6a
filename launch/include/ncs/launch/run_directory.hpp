// A run directory that never lies: the run is written into "<dir>.incomplete" and renamed
// to <dir> only once complete, under a lock against a second writer, without following a
// symbolic link, with every write checked. An interrupted run stays "<dir>.incomplete".
#pragma once

#include <cstddef>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <streambuf>
#include <string>
#include <string_view>
#include <vector>

namespace ncs {

/// A run directory refused or a write into it failed; the message names the path.
class RunDirectoryError : public std::runtime_error {
 public:
  /// `refusal`: nothing is wrong with the machine, the request was refused (exit 2).
  RunDirectoryError(const std::string& what, bool refusal)
      : std::runtime_error(what), refusal_(refusal) {}
  bool refusal() const { return refusal_; }

 private:
  bool refusal_;
};

/// One file of a run, created new (O_EXCL, O_NOFOLLOW) and written through a buffer whose
/// every write(2) is checked. stream() serves code that writes to a std::ostream; a failed
/// write sets its badbit and close() throws with the cause (e.g. "No space left on device").
class RunFile {
 public:
  RunFile(int dir_fd, std::string path_for_messages, const std::string& name);
  /// Writes to an open descriptor, which it then owns (e.g. /dev/full in a test).
  RunFile(int adopted_fd, std::string path_for_messages);
  ~RunFile();
  RunFile(const RunFile&) = delete;
  RunFile& operator=(const RunFile&) = delete;

  /// Appends to the buffer, writing it out when full; throws RunDirectoryError on failure.
  void write(std::string_view bytes);
  /// Hands the buffer to the kernel (a SIGKILL after this loses nothing); throws on failure.
  void flush();
  /// flush(), fsync(2) and close(2), each checked; throws RunDirectoryError on failure.
  void close();
  std::ostream& stream() { return stream_; }
  const std::string& path() const { return path_; }
  /// The first failed write's errno (0: none), also when it came through stream().
  int error() const { return errno_; }

 private:
  class Buffer : public std::streambuf {
   public:
    explicit Buffer(RunFile& file) : file_(file) {}

   protected:
    int_type overflow(int_type c) override;
    std::streamsize xsputn(const char* s, std::streamsize n) override;
    int sync() override;

   private:
    RunFile& file_;
  };
  bool write_out(const char* data, std::size_t size);  // false: errno_ set
  [[noreturn]] void fail(const char* what) const;

  int fd_ = -1;
  std::string path_;
  std::string buffer_;
  int errno_ = 0;
  Buffer streambuf_{*this};
  std::ostream stream_{&streambuf_};
};

class RunDirectory {
 public:
  /// The names a run writes; --force replaces a directory that holds nothing else.
  static const std::vector<std::string>& run_file_names();

  /// Locks `path` (flock on "<parent>/.<name>.lock"), then creates "<path>.incomplete" to
  /// write into. Refuses (RunDirectoryError::refusal()) a path that is a symbolic link or
  /// not a directory, one another process is writing, an earlier run in `path` or an
  /// interrupted one in "<path>.incomplete" unless `force` (and even then a directory
  /// holding files no run writes), and a path naming no directory ("", ".", "..", "/").
  RunDirectory(const std::string& path, bool force);
  /// Releases the lock. Without commit() the run stays in "<path>.incomplete".
  ~RunDirectory();
  RunDirectory(const RunDirectory&) = delete;
  RunDirectory& operator=(const RunDirectory&) = delete;

  /// Creates file `name` in the directory being written.
  std::unique_ptr<RunFile> create(const std::string& name) const;
  /// Absolute path of the directory being written (for children and the event log).
  const std::string& incomplete_path() const { return incomplete_abs_; }
  /// `path` as given: where the run is once committed.
  const std::string& path() const { return path_; }
  /// Makes the run durable (fsync) and renames it into place, replacing an earlier run
  /// under `force`; the run is then at path(). Throws RunDirectoryError on failure.
  void commit();

 private:
  void lock();
  void unlock() noexcept;
  void check_replaceable(const std::string& name, const char* what) const;

  std::string path_, parent_, name_, incomplete_name_, incomplete_abs_;
  bool force_ = false;
  bool committed_ = false;
  int parent_fd_ = -1, lock_fd_ = -1, dir_fd_ = -1;
};

}  // namespace ncs
