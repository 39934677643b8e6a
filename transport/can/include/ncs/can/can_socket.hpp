// A SocketCAN CAN_RAW socket on one interface: filters, classic and FD, receive timestamps,
// error frames and ENOBUFS counted. Non-blocking; every syscall error names the interface.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ncs/can/frame.hpp"
#include "ncs/transport/file_descriptor.hpp"

namespace ncs::can {

struct CanSocketOptions {
  bool fd = false;  ///< enable CAN FD frames (CAN_RAW_FD_FRAMES); needs MTU 72
  /// Receive only these 11-bit ids (empty: receive nothing but error frames).
  std::vector<std::uint32_t> ids;
  bool receive_own = false;  ///< CAN_RAW_RECV_OWN_MSGS (tests)
  /// Receive buffer [bytes] (SO_RCVBUFFORCE as root, else SO_RCVBUF up to rmem_max): one
  /// classic frame costs about 700 bytes of it, so the kernel default holds ~300 frames.
  int receive_buffer_bytes = 1 << 20;
  /// After ENOBUFS, sends are refused for this long, doubling up to backoff_max_ns [ns].
  std::int64_t backoff_initial_ns = 500'000;
  std::int64_t backoff_max_ns = 50'000'000;
};

struct CanSocketCounters {
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_received = 0;
  std::uint64_t enobufs = 0;        ///< writes the kernel refused with ENOBUFS (queue full)
  std::uint64_t backoff_drops = 0;  ///< frames not attempted while backing off after ENOBUFS
  std::uint64_t error_frames = 0;   ///< CAN_ERR_FLAG frames (bus errors, controller states)
  std::uint64_t kernel_drops = 0;   ///< SO_RXQ_OVFL: frames the kernel dropped for us
  std::uint64_t bad_receives = 0;   ///< reads of a size that is no CAN or CAN FD frame
};

/// A received frame with its kernel receive timestamp (SO_TIMESTAMPNS, CLOCK_REALTIME) [ns].
struct ReceivedFrame {
  Frame frame;
  std::int64_t timestamp_ns = 0;
};

class CanSocket {
 public:
  /// Opens and binds CAN_RAW on `iface`. Throws std::system_error naming the interface, or
  /// std::runtime_error with a hint (no such interface, no CAN in the kernel, FD needs MTU 72).
  CanSocket(std::string iface, const CanSocketOptions& options);

  /// Writes one frame. Returns false (and counts) on ENOBUFS or while backing off; throws on
  /// any other error. `now_ns` is CLOCK_MONOTONIC [ns] for the backoff.
  bool send(const Frame& frame, std::int64_t now_ns);
  /// Replaces the receive filter (the same semantics as CanSocketOptions::ids).
  void set_filter(const std::vector<std::uint32_t>& ids);
  /// Reads one frame if one is queued; error frames are counted and skipped.
  std::optional<ReceivedFrame> receive();

  [[nodiscard]] int fd() const { return fd_.get(); }
  [[nodiscard]] const std::string& iface() const { return iface_; }
  [[nodiscard]] const CanSocketCounters& counters() const { return counters_; }
  [[nodiscard]] bool fd_frames() const { return fd_frames_; }

 private:
  std::string iface_;
  transport::FileDescriptor fd_;
  bool fd_frames_;
  CanSocketOptions options_;
  CanSocketCounters counters_;
  std::int64_t blocked_until_ns_ = 0;
  std::int64_t backoff_ns_ = 0;
  std::uint32_t last_overflow_ = 0;
};

/// True when `iface` exists and is a CAN interface (ARPHRD_CAN).
bool is_can_interface(const std::string& iface);

}  // namespace ncs::can
