#include "event_log.hpp"

#include <fcntl.h>

#include <limits>

namespace ncs {

namespace {

// LCM's log record: sync word, event number, timestamp, channel and data lengths, all
// big-endian, then the channel name and the data (lcm/eventlog.c).
constexpr std::uint32_t kSyncWord = 0xEDA1DA01;

template <class T>
void put_big_endian(std::string& out, T value) {
  for (int shift = (static_cast<int>(sizeof(T)) - 1) * 8; shift >= 0; shift -= 8)
    out.push_back(static_cast<char>((static_cast<std::uint64_t>(value) >> shift) & 0xFF));
}

}  // namespace

EventLogWriter::EventLogWriter(const std::string& path)
    : file_(std::make_unique<RunFile>(AT_FDCWD, path, path)) {}

void EventLogWriter::write(std::int64_t timestamp_us, const std::string& channel, const void* data,
                           std::size_t size) {
  constexpr auto kMax = static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max());
  if (channel.size() > kMax || size > kMax)
    throw RunDirectoryError("an event too large for an LCM log on channel " + channel, false);
  record_.clear();
  put_big_endian(record_, kSyncWord);
  put_big_endian(record_, static_cast<std::int64_t>(events_));
  put_big_endian(record_, timestamp_us);
  put_big_endian(record_, static_cast<std::int32_t>(channel.size()));
  put_big_endian(record_, static_cast<std::int32_t>(size));
  record_ += channel;
  record_.append(static_cast<const char*>(data), size);
  file_->write(record_);
  ++events_;
}

}  // namespace ncs
