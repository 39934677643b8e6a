// timeseries.csv formatted and written on a thread of its own. Formatting a row of 25
// numbers at 10 significant digits costs about what the loop spends on a sample, so with
// the CSV `ncs sim` ran at 0.42 of its loop rate; here the loop only stores the numbers.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <mutex>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

namespace ncs {

/// Rows of cells, handed in batches to threads (kThreads by default) that format them as
/// csv_number.hpp does (byte for byte what the loop wrote itself before) and write them to
/// `out` in order. Nothing else may touch `out` until close() returns. Memory is bounded:
/// the loop waits when kMaxBatches batches are queued.
class CsvRowWriter {
 public:
  static constexpr std::size_t kRowsPerBatch = 1024;
  static constexpr std::size_t kMaxBatches = 8;
  /// Formatting threads by default. On 2 cores one and two measured the same (0.56 and 0.55
  /// of the loop rate with the CSV, README "Performance"): the loop's own thread takes the
  /// other core. The hand-off keeps the rows in order for any count (tested up to 4).
  static constexpr std::size_t kThreads = 1;

  /// `threads` formatting threads, at least one.
  explicit CsvRowWriter(std::ostream& out, std::size_t threads = kThreads);
  /// close(), swallowing what it would throw (a destructor in an unwinding stack).
  ~CsvRowWriter();
  CsvRowWriter(const CsvRowWriter&) = delete;
  CsvRowWriter& operator=(const CsvRowWriter&) = delete;

  /// The first cell of a row: a time [s] with 9 decimals ("%.9f").
  void time(double t_s) { cells_.push_back(Cell{Kind::kTime, {.v = t_s}}); }
  /// ",k".
  void count(std::uint64_t k) { cells_.push_back(Cell{Kind::kCount, {.k = k}}); }
  /// ",v" with 10 significant digits ("%.10g").
  void number(double v) { cells_.push_back(Cell{Kind::kNumber, {.v = v}}); }
  /// "," (a value not heard).
  void empty() { cells_.push_back(Cell{Kind::kEmpty, {.k = 0}}); }
  /// ",1" or ",0".
  void flag(bool on) { cells_.push_back(Cell{Kind::kFlag, {.k = on ? 1u : 0u}}); }
  /// Ends the row ("\n").
  void end_row();

  /// Writes every row, stops the thread and flushes `out`; rethrows what the thread threw.
  /// Idempotent.
  void close();

 private:
  enum class Kind : std::uint8_t { kTime, kCount, kNumber, kEmpty, kFlag, kEnd };
  struct Cell {
    Kind kind;
    union {
      double v;
      std::uint64_t k;
    } value;
  };
  using Batch = std::vector<Cell>;

  void hand_over();  // the batch being filled goes to the queue
  void run();        // one formatting thread
  static void format(const Batch& batch, std::string& text);

  std::ostream& out_;
  std::size_t thread_count_;
  Batch cells_;
  std::size_t rows_in_batch_ = 0;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Batch> queue_;
  std::vector<Batch> spare_;   // drained batches, their buffers reused
  std::uint64_t taken_ = 0;    // batches taken off the queue, in order
  std::uint64_t written_ = 0;  // batches on `out`: the next to write is batch written_
  bool closing_ = false;
  std::exception_ptr failure_;
  std::vector<std::thread> threads_;  // last: started once the rest exists
};

}  // namespace ncs
