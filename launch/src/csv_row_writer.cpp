#include "ncs/launch/csv_row_writer.hpp"

#include <algorithm>

#include "ncs/launch/csv_number.hpp"

namespace ncs {

CsvRowWriter::CsvRowWriter(std::ostream& out, std::size_t threads)
    : out_(out), thread_count_(std::max<std::size_t>(threads, 1)) {
  cells_.reserve(kRowsPerBatch * 32);
  for (std::size_t i = 0; i < thread_count_; ++i) threads_.emplace_back([this] { run(); });
}

CsvRowWriter::~CsvRowWriter() {
  try {
    close();
  } catch (...) {
    // The stream's own state says it failed; the caller that closes it reports that.
  }
}

void CsvRowWriter::end_row() {
  cells_.push_back(Cell{Kind::kEnd, {.k = 0}});
  if (++rows_in_batch_ >= kRowsPerBatch) hand_over();
}

void CsvRowWriter::hand_over() {
  if (cells_.empty()) return;
  Batch next;
  {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [this] { return queue_.size() < kMaxBatches || failure_; });
    if (failure_) {
      cells_.clear();  // the thread has stopped writing; say so at close()
      rows_in_batch_ = 0;
      return;
    }
    queue_.push_back(std::move(cells_));
    if (!spare_.empty()) {
      next = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  changed_.notify_all();
  next.clear();
  if (next.capacity() == 0) next.reserve(kRowsPerBatch * 32);
  cells_ = std::move(next);
  rows_in_batch_ = 0;
}

void CsvRowWriter::close() {
  if (threads_.empty()) return;
  hand_over();
  {
    const std::lock_guard lock(mutex_);
    closing_ = true;
  }
  changed_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
  out_.flush();
  if (failure_) std::rethrow_exception(failure_);
}

// Batches are formatted concurrently and written in the order they were taken: the
// thread holding batch `written_` writes it while the others format the next ones.
void CsvRowWriter::run() {
  std::string text;
  for (;;) {
    Batch batch;
    std::uint64_t id = 0;
    {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [this] { return !queue_.empty() || closing_ || failure_; });
      if (failure_ || queue_.empty()) return;  // failed, or closing and everything taken
      batch = std::move(queue_.front());
      queue_.pop_front();
      id = taken_++;
    }
    changed_.notify_all();  // room in the queue
    try {
      format(batch, text);
      {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return written_ == id || failure_; });
        if (failure_) return;
      }
      // Only the holder of batch written_ gets here, so the stream has one writer.
      out_.write(text.data(), static_cast<std::streamsize>(text.size()));
    } catch (...) {
      const std::lock_guard lock(mutex_);
      failure_ = std::current_exception();
      queue_.clear();
      changed_.notify_all();
      return;
    }
    batch.clear();
    {
      const std::lock_guard lock(mutex_);
      ++written_;
      if (spare_.size() < thread_count_) spare_.push_back(std::move(batch));
    }
    changed_.notify_all();
  }
}

void CsvRowWriter::format(const Batch& batch, std::string& text) {
  text.clear();
  for (const Cell& c : batch) {
    switch (c.kind) {
      case Kind::kTime:
        append_csv_time(text, c.value.v);
        break;
      case Kind::kCount:
        text += ',';
        append_csv_count(text, c.value.k);
        break;
      case Kind::kNumber:
        append_csv_number(text, c.value.v);
        break;
      case Kind::kEmpty:
        text += ',';
        break;
      case Kind::kFlag:
        text += c.value.k != 0 ? ",1" : ",0";
        break;
      case Kind::kEnd:
        text += '\n';
        break;
    }
  }
}

}  // namespace ncs
