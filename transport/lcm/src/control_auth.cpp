#include "ncs/transport/control_auth.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "ncs/core/counters.hpp"
#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/protocol.hpp"

namespace ncs::transport {

namespace {

constexpr std::string_view kKeysHeader = "ncs-control-keys 1";
constexpr std::string_view kKdfLabel = "ncs control plane";

std::string hex_of(const AesKey& key) {
  std::string out;
  for (const auto b : key) fmt::format_to(std::back_inserter(out), "{:02x}", b);
  return out;
}

// A sender name fits the trailer's field and is printable: what a heartbeat names.
bool valid_sender(std::string_view name) {
  if (name.empty() || name.size() > kSenderFieldBytes) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

void put_u64(std::uint8_t* at, std::uint64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) at[i] = static_cast<std::uint8_t>(v & 0xff);
}

std::uint64_t get_u64(const std::uint8_t* at) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | at[i];
  return v;
}

}  // namespace

AesKey derive_sender_key(const AesKey& run_key, std::string_view sender) {
  // SP 800-108 counter mode: [i]_8 || Label || 0x00 || Context || [L]_16, L = 128 bits.
  std::string input(1, '\x01');
  input += kKdfLabel;
  input += '\0';
  input += sender;
  input += '\x00';
  input += '\x80';
  AesCmac prf(run_key);
  const CmacTag t = prf.tag({reinterpret_cast<const std::uint8_t*>(input.data()), input.size()});
  AesKey key{};
  std::copy(t.begin(), t.end(), key.begin());
  return key;
}

AesKey random_run_key() {
  AesKey key{};
  if (RAND_bytes(key.data(), static_cast<int>(key.size())) != 1)
    throw std::runtime_error("RAND_bytes failed: no run key for the control plane");
  return key;
}

ControlKeys ControlKeys::from_run_key(const AesKey& run_key) {
  ControlKeys k;
  k.run_key_ = run_key;
  return k;
}

std::optional<AesKey> ControlKeys::key_of(const std::string& sender) const {
  if (const auto it = keys_.find(sender); it != keys_.end()) return it->second;
  if (run_key_ && valid_sender(sender)) return derive_sender_key(*run_key_, sender);
  return std::nullopt;
}

std::string ControlKeys::serialize() const {
  std::string out(kKeysHeader);
  out += '\n';
  for (const auto& [sender, key] : keys_) out += sender + ' ' + hex_of(key) + '\n';
  return out;
}

ControlKeys ControlKeys::subset(const std::vector<std::string>& senders) const {
  ControlKeys out;
  for (const auto& s : senders)
    if (const auto key = key_of(s)) out.add(s, *key);
  return out;
}

ControlKeys ControlKeys::parse(std::string_view text, const std::string& where) {
  std::istringstream in{std::string(text)};
  std::string line;
  if (!std::getline(in, line) || line != kKeysHeader)
    throw std::runtime_error(
        fmt::format("control-plane keys from {}: the first line is not '{}'", where, kKeysHeader));
  ControlKeys out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream fields(line);
    std::string sender, hex, extra;
    fields >> sender >> hex;
    const bool hex_ok = hex.size() == 32 && std::all_of(hex.begin(), hex.end(), [](char c) {
                          return std::isxdigit(static_cast<unsigned char>(c)) != 0;
                        });
    if (!valid_sender(sender) || !hex_ok || (fields >> extra))
      throw std::runtime_error(
          fmt::format("control-plane keys from {}, line {}: expected 'SENDER <32 hex digits>'",
                      where, line_no));
    out.add(sender, parse_key_text(hex, where));  // 32 hex digits, checked above
  }
  return out;
}

namespace {

constexpr std::size_t kMaxKeyText = 64 * 1024;  // a handful of keys; anything longer is wrong

// Reads `fd` to its end, at most kMaxKeyText bytes; throws naming `where`.
std::string read_all(int fd, const std::string& where) {
  std::string text;
  char chunk[4096];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      throw std::runtime_error(fmt::format("{}: read failed: {}", where, std::strerror(errno)));
    if (n == 0) return text;
    text.append(chunk, static_cast<std::size_t>(n));
    if (text.size() > kMaxKeyText)
      throw std::runtime_error(fmt::format("{}: more than {} bytes", where, kMaxKeyText));
  }
}

}  // namespace

AesKey read_private_key_file(const std::string& path) {
  const std::string where = "control-plane key file " + path;
  FileDescriptor fd(::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC));
  if (!fd.valid())
    throw std::runtime_error(
        fmt::format("{}: cannot be opened: {}", where,
                    errno == ELOOP ? "it is a symbolic link" : std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0)
    throw std::runtime_error(fmt::format("{}: fstat failed: {}", where, std::strerror(errno)));
  if (!S_ISREG(st.st_mode)) throw std::runtime_error(where + ": not a regular file");
  if (st.st_uid != ::geteuid())
    throw std::runtime_error(fmt::format("{}: owned by uid {}, not by this user (uid {})", where,
                                         st.st_uid, ::geteuid()));
  if ((st.st_mode & 077) != 0)
    throw std::runtime_error(fmt::format(
        "{}: mode {:04o} lets group or others read it; chmod 600 it", where, st.st_mode & 07777));
  return parse_key_text(read_all(fd.get(), where), where);
}

ControlKeys control_keys_from_environment(const std::string& process) {
  if (const char* fd_text = std::getenv(kControlKeyFdEnv)) {
    const std::string where = fmt::format("{}={}", kControlKeyFdEnv, fd_text);
    const std::string_view v(fd_text);
    int fd = -1;
    const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), fd);
    if (ec != std::errc{} || end != v.data() + v.size() || fd < 0)
      throw std::runtime_error(where + ": not a descriptor number");
    FileDescriptor pipe(fd);  // ours now: closed when read
    ::fcntl(fd, F_SETFD, FD_CLOEXEC);
    const std::string text = read_all(fd, where);
    ::unsetenv(kControlKeyFdEnv);
    return ControlKeys::parse(text, where);
  }
  if (const char* path = std::getenv(kControlKeyFileEnv))
    return ControlKeys::from_run_key(read_private_key_file(path));
  throw std::runtime_error(fmt::format(
      "no control-plane key for {}: `ncs run` hands one to the processes it starts; one "
      "started by hand needs {}=FILE, a run key (32 hex digits, e.g. `openssl rand -hex 16`) "
      "in a file of mode 0600, the same file the launcher is given",
      process, kControlKeyFileEnv));
}

const char* to_string(AuthVerdict v) {
  switch (v) {
    case AuthVerdict::kAccepted:
      return "accepted";
    case AuthVerdict::kMalformed:
      return "malformed";
    case AuthVerdict::kUnknownSender:
      return "unknown_sender";
    case AuthVerdict::kBadMac:
      return "bad_mac";
    case AuthVerdict::kReplayed:
      return "replayed";
  }
  return "?";
}

std::uint64_t AuthCounters::refused() const {
  return std::accumulate(by_verdict.begin(), by_verdict.end(), std::uint64_t{0}) -
         (*this)[AuthVerdict::kAccepted];
}

AuthCounters& AuthCounters::operator+=(const AuthCounters& o) {
  for (std::size_t i = 0; i < by_verdict.size(); ++i) by_verdict[i] += o.by_verdict[i];
  return *this;
}

ControlAuthenticator::ControlAuthenticator(std::string self, ControlKeys keys)
    : self_(std::move(self)), keys_(std::move(keys)) {
  if (!valid_sender(self_))
    throw std::runtime_error(fmt::format("control plane: '{}' is not a sender name", self_));
  if (mac_of(self_) == nullptr)
    throw std::runtime_error(fmt::format("control plane: no key to sign as '{}'", self_));
}

AesCmac* ControlAuthenticator::mac_of(const std::string& sender) {
  auto it = macs_.find(sender);
  if (it == macs_.end()) {
    const auto key = keys_.key_of(sender);  // derived once per sender, not per datagram
    if (!key) return nullptr;
    it = macs_.emplace(sender, AesCmac(*key)).first;
  }
  return &it->second;
}

CmacTag ControlAuthenticator::tag(AesCmac& mac, const std::string& channel,
                                  const std::uint8_t* data, std::size_t signed_bytes) {
  scratch_.resize(channel.size() + 1 + signed_bytes);
  std::memcpy(scratch_.data(), channel.data(), channel.size());
  scratch_[channel.size()] = 0;
  std::memcpy(scratch_.data() + channel.size() + 1, data, signed_bytes);
  return mac.tag(scratch_);
}

void ControlAuthenticator::seal(const std::string& channel, std::span<const std::uint8_t> body,
                                std::vector<std::uint8_t>& out) {
  out.assign(body.begin(), body.end());
  const std::size_t at = out.size();
  out.resize(at + kTrailerBytes, 0);
  std::copy(self_.begin(), self_.end(), out.begin() + static_cast<std::ptrdiff_t>(at));
  put_u64(out.data() + at + kSenderFieldBytes, next_seq_++);
  std::copy(kTrailerMagic.begin(), kTrailerMagic.end(),
            out.begin() + static_cast<std::ptrdiff_t>(at + kSenderFieldBytes + 8));
  const std::size_t signed_bytes = out.size() - kTagBytes;
  const CmacTag t = tag(macs_.at(self_), channel, out.data(), signed_bytes);
  std::copy(t.begin(), t.end(), out.begin() + static_cast<std::ptrdiff_t>(signed_bytes));
}

AuthVerdict ControlAuthenticator::open(const std::string& channel, const std::uint8_t* data,
                                       std::size_t size, const std::vector<std::string>& senders,
                                       std::string& sender, std::size_t& body_size) {
  if (size < kTrailerBytes) return AuthVerdict::kMalformed;
  const std::size_t at = size - kTrailerBytes;
  const std::uint8_t* trailer = data + at;
  if (!std::equal(kTrailerMagic.begin(), kTrailerMagic.end(), trailer + kSenderFieldBytes + 8))
    return AuthVerdict::kMalformed;
  // The name, then only NUL padding.
  const auto* field = reinterpret_cast<const char*>(trailer);
  const std::size_t len = std::find(field, field + kSenderFieldBytes, '\0') - field;
  const std::string name(field, len);
  if (!valid_sender(name) ||
      std::any_of(field + len, field + kSenderFieldBytes, [](char c) { return c != '\0'; }))
    return AuthVerdict::kMalformed;
  if (std::find(senders.begin(), senders.end(), name) == senders.end())
    return AuthVerdict::kUnknownSender;
  AesCmac* mac = mac_of(name);  // only names in `senders`: the cache stays small
  if (mac == nullptr) return AuthVerdict::kUnknownSender;
  const std::size_t signed_bytes = size - kTagBytes;
  const CmacTag expected = tag(*mac, channel, data, signed_bytes);
  if (CRYPTO_memcmp(expected.data(), data + signed_bytes, kTagBytes) != 0)
    return AuthVerdict::kBadMac;
  const std::uint64_t seq = get_u64(trailer + kSenderFieldBytes);
  auto& last = last_seq_[{name, channel}];  // 0 until heard: every sequence starts at 1
  if (seq <= last) return AuthVerdict::kReplayed;
  last = seq;
  sender = name;
  body_size = at;
  return AuthVerdict::kAccepted;
}

AuthCounters ControlAuthenticator::totals() const {
  AuthCounters t;
  for (const auto& [channel, c] : by_channel_) t += c;
  return t;
}

void ControlAuthenticator::append_counters(CounterList& out) const {
  const AuthCounters t = totals();
  for (const AuthVerdict v : kAuthVerdicts)
    add_counter(out, std::string("control.") + to_string(v), t[v]);
}

}  // namespace ncs::transport
