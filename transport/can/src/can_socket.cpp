#include "ncs/can/can_socket.hpp"

#include <fmt/format.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <net/if_arp.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace ncs::can {

using transport::check_syscall;
using transport::FileDescriptor;
using transport::throw_errno;

namespace {

ifreq request_for(const std::string& iface) {
  ifreq ifr{};
  if (iface.empty() || iface.size() >= IFNAMSIZ)
    throw std::invalid_argument(fmt::format("CAN interface name '{}' is not valid", iface));
  std::memcpy(ifr.ifr_name, iface.c_str(), iface.size());
  return ifr;
}

void set_option(int fd, int level, int name, const void* value, socklen_t len,
                const std::string& what) {
  check_syscall(::setsockopt(fd, level, name, value, len), what);
}

}  // namespace

bool is_can_interface(const std::string& iface) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  const FileDescriptor sock(fd);
  ifreq ifr = request_for(iface);
  if (::ioctl(sock.get(), SIOCGIFHWADDR, &ifr) < 0) return false;
  return ifr.ifr_hwaddr.sa_family == ARPHRD_CAN;
}

CanSocket::CanSocket(std::string iface, const CanSocketOptions& options)
    : iface_(std::move(iface)), fd_frames_(options.fd), options_(options) {
  const int raw = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (raw < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT || err == EINVAL)
      throw std::runtime_error(fmt::format(
          "CAN socket for {}: this kernel has no SocketCAN (CAN_RAW) support ({}); load the can "
          "and can_raw modules, or run the vcan tests through their VM harness",
          iface_, std::strerror(err)));
    throw_errno(err, fmt::format("socket(PF_CAN, CAN_RAW) for {}", iface_));
  }
  fd_.reset(raw);

  ifreq ifr = request_for(iface_);
  if (::ioctl(fd_.get(), SIOCGIFINDEX, &ifr) < 0) {
    const int err = errno;
    if (err == ENODEV)
      throw std::runtime_error(
          fmt::format("CAN interface {} does not exist (create it with `ncs vcan up {}{}`)", iface_,
                      options.fd ? "--fd " : "", iface_));
    throw_errno(err, fmt::format("ioctl(SIOCGIFINDEX, {})", iface_));
  }
  const int index = ifr.ifr_ifindex;

  if (options.fd) {
    ifreq mtu = request_for(iface_);
    check_syscall(::ioctl(fd_.get(), SIOCGIFMTU, &mtu),
                  fmt::format("ioctl(SIOCGIFMTU, {})", iface_));
    if (mtu.ifr_mtu != CANFD_MTU)
      throw std::runtime_error(
          fmt::format("CAN interface {} has MTU {}; CAN FD needs MTU {} (`ncs vcan up --fd {}`)",
                      iface_, mtu.ifr_mtu, CANFD_MTU, iface_));
    const int on = 1;
    set_option(fd_.get(), SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on,
               fmt::format("setsockopt(CAN_RAW_FD_FRAMES, {})", iface_));
  }

  set_filter(options.ids);
  const can_err_mask_t errors = CAN_ERR_MASK;
  set_option(fd_.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors,
             fmt::format("setsockopt(CAN_RAW_ERR_FILTER, {})", iface_));
  if (options.receive_own) {
    const int on = 1;
    set_option(fd_.get(), SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on,
               fmt::format("setsockopt(CAN_RAW_RECV_OWN_MSGS, {})", iface_));
  }
  const int on = 1;
  set_option(fd_.get(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on,
             fmt::format("setsockopt(SO_TIMESTAMPNS, {})", iface_));
  set_option(fd_.get(), SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on,
             fmt::format("setsockopt(SO_RXQ_OVFL, {})", iface_));

  if (options.receive_buffer_bytes > 0) {
    const int bytes = options.receive_buffer_bytes;
    if (::setsockopt(fd_.get(), SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes) < 0) {
      if (errno != EPERM) throw_errno(errno, fmt::format("setsockopt(SO_RCVBUFFORCE, {})", iface_));
      set_option(fd_.get(), SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes,
                 fmt::format("setsockopt(SO_RCVBUF, {})", iface_));
    }
  }

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = index;
  check_syscall(::bind(fd_.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr),
                fmt::format("bind(CAN_RAW, {})", iface_));
}

void CanSocket::set_filter(const std::vector<std::uint32_t>& ids) {
  // Exact standard ids only: extended-format and remote frames never match.
  std::vector<can_filter> filters;
  for (const std::uint32_t id : ids)
    filters.push_back({id & CAN_SFF_MASK, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG});
  set_option(fd_.get(), SOL_CAN_RAW, CAN_RAW_FILTER, filters.empty() ? nullptr : filters.data(),
             static_cast<socklen_t>(filters.size() * sizeof(can_filter)),
             fmt::format("setsockopt(CAN_RAW_FILTER, {})", iface_));
}

bool CanSocket::send(const Frame& frame, std::int64_t now_ns) {
  if (now_ns < blocked_until_ns_) {
    ++counters_.backoff_drops;
    return false;
  }
  canfd_frame out{};
  out.can_id = frame.id & CAN_SFF_MASK;
  out.len = frame.len;
  std::memcpy(out.data, frame.data.data(), frame.len);
  std::size_t size = CAN_MTU;
  if (frame.fd) {
    if (!fd_frames_)
      throw std::logic_error(fmt::format("CAN FD frame on {}, a socket opened without FD", iface_));
    size = CANFD_MTU;
  } else if (frame.len > CAN_MAX_DLEN) {
    throw std::logic_error(fmt::format("classic CAN frame with {} bytes on {}", frame.len, iface_));
  }
  const ssize_t n = ::write(fd_.get(), &out, size);
  if (n < 0) {
    const int err = errno;
    if (err == ENOBUFS || err == EAGAIN) {
      // The interface queue is full (txqueuelen): drop this frame, back off exponentially.
      ++counters_.enobufs;
      backoff_ns_ = backoff_ns_ == 0 ? options_.backoff_initial_ns
                                     : std::min(2 * backoff_ns_, options_.backoff_max_ns);
      blocked_until_ns_ = now_ns + backoff_ns_;
      return false;
    }
    throw_errno(err, fmt::format("write(CAN frame 0x{:03X}, {})", frame.id, iface_));
  }
  if (static_cast<std::size_t>(n) != size)
    throw std::runtime_error(
        fmt::format("write(CAN frame, {}): short write of {} bytes", iface_, n));
  backoff_ns_ = 0;
  ++counters_.frames_sent;
  return true;
}

std::optional<ReceivedFrame> CanSocket::receive() {
  for (;;) {
    canfd_frame in{};
    iovec iov{&in, sizeof in};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_.get(), &msg, MSG_DONTWAIT);
    if (n < 0) {
      const int err = errno;
      if (err == EAGAIN || err == EWOULDBLOCK) return std::nullopt;
      if (err == EINTR) continue;
      if (err == ENETDOWN)
        throw std::runtime_error(fmt::format("CAN interface {} went down", iface_));
      throw_errno(err, fmt::format("recvmsg(CAN_RAW, {})", iface_));
    }
    ReceivedFrame out;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SO_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        out.timestamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t dropped = 0;
        std::memcpy(&dropped, CMSG_DATA(c), sizeof dropped);
        counters_.kernel_drops += dropped - last_overflow_;  // a running total, wraps mod 2^32
        last_overflow_ = dropped;
      }
    }
    if (static_cast<std::size_t>(n) != CAN_MTU && static_cast<std::size_t>(n) != CANFD_MTU) {
      ++counters_.bad_receives;
      continue;
    }
    if (in.can_id & CAN_ERR_FLAG) {
      ++counters_.error_frames;
      continue;
    }
    out.frame.fd = static_cast<std::size_t>(n) == CANFD_MTU;
    out.frame.id = in.can_id & CAN_SFF_MASK;
    out.frame.len = std::min<std::uint8_t>(in.len, out.frame.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN);
    std::memcpy(out.frame.data.data(), in.data, out.frame.len);
    ++counters_.frames_received;
    return out;
  }
}

}  // namespace ncs::can
