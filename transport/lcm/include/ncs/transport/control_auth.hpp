// The authenticated control plane: a trailer after an LCM message's encoded bytes with the
// sender, a per-sender sequence number and an AES-128-CMAC under the sender's key.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ncs/core/counters.hpp"
#include "ncs/transport/aes_cmac.hpp"

namespace ncs::transport {

// Trailer layout, appended to the lcm-gen encoding of the message (which it leaves intact,
// so LCM's own readers still decode a logged datagram's body):
//   sender [16 bytes, the name NUL-padded] | seq [uint64, big-endian] | magic "NCA1" |
//   tag [16 bytes] = CMAC(K_sender, channel | 0x00 | body | sender | seq | magic)
// The channel is inside the tag, so a datagram replayed on another channel is forged.
inline constexpr std::size_t kSenderFieldBytes = 16;
inline constexpr std::size_t kTagBytes = 16;
inline constexpr std::size_t kTrailerBytes = kSenderFieldBytes + 8 + 4 + kTagBytes;  // 44
inline constexpr std::array<std::uint8_t, 4> kTrailerMagic = {'N', 'C', 'A', '1'};

/// The key of `sender`'s messages under `run_key`: NIST SP 800-108 counter-mode KDF with
/// AES-CMAC as its PRF, one block, label "ncs control plane", context the sender's name.
AesKey derive_sender_key(const AesKey& run_key, std::string_view sender);

/// A fresh 128-bit run key from OpenSSL's RAND_bytes; throws std::runtime_error if the
/// generator fails.
AesKey random_run_key();

/// The keys one process holds: the run key (which derives any sender's), or single
/// senders' keys as the launcher hands them to a child.
class ControlKeys {
 public:
  static ControlKeys from_run_key(const AesKey& run_key);
  /// Parses serialize()'s text; throws std::runtime_error naming `where` on anything else.
  static ControlKeys parse(std::string_view text, const std::string& where);

  void add(const std::string& sender, const AesKey& key) { keys_[sender] = key; }
  [[nodiscard]] std::optional<AesKey> key_of(const std::string& sender) const;
  /// "ncs-control-keys 1\n" and one "SENDER HEX" line per sender key (no run key).
  [[nodiscard]] std::string serialize() const;
  /// The keys of `senders` only (derived from the run key when this holds it).
  [[nodiscard]] ControlKeys subset(const std::vector<std::string>& senders) const;

 private:
  std::optional<AesKey> run_key_;
  std::map<std::string, AesKey> keys_;
};

/// A run key from a file the user keeps private: a regular file (no symbolic link followed)
/// owned by the caller's effective user, with no permission for group or others (0600 or
/// stricter), holding 32 hex digits (read_key_file's format). Throws std::runtime_error
/// naming the file and what is wrong.
AesKey read_private_key_file(const std::string& path);

/// The keys of process `process`, handed to it out of band (protocol.hpp): the pipe named by
/// NCS_CONTROL_KEY_FD (read to its end, closed, and the variable removed), else the run key
/// file NCS_CONTROL_KEY_FILE names. Throws std::runtime_error saying how to give one when
/// there is neither, or naming the source when it is unusable.
ControlKeys control_keys_from_environment(const std::string& process);

/// Why a received control-plane datagram was refused (or that it was not).
enum class AuthVerdict {
  kAccepted,
  kMalformed,      ///< no trailer, a bad magic or sender field, or a body that does not decode
  kUnknownSender,  ///< a sender this channel does not take, or one without a key here
  kBadMac,         ///< the tag does not verify: forged, altered, or under another key
  kReplayed,       ///< a genuine tag, but a sequence number not above the last one heard
};
inline constexpr std::array kAuthVerdicts{AuthVerdict::kAccepted, AuthVerdict::kMalformed,
                                          AuthVerdict::kUnknownSender, AuthVerdict::kBadMac,
                                          AuthVerdict::kReplayed};
/// The verdict's name in counters ("control.<name>") and summary.json.
const char* to_string(AuthVerdict v);

/// Per-reason counts of received datagrams on one channel (or over all of them).
struct AuthCounters {
  std::array<std::uint64_t, kAuthVerdicts.size()> by_verdict{};
  void count(AuthVerdict v) { ++by_verdict[static_cast<std::size_t>(v)]; }
  [[nodiscard]] std::uint64_t operator[](AuthVerdict v) const {
    return by_verdict[static_cast<std::size_t>(v)];
  }
  [[nodiscard]] std::uint64_t refused() const;
  AuthCounters& operator+=(const AuthCounters& o);
};

/// Signs what one process sends and verifies what it receives. Single-threaded.
class ControlAuthenticator {
 public:
  /// `self` signs with keys.key_of(self); throws std::runtime_error when it has none.
  ControlAuthenticator(std::string self, ControlKeys keys);

  [[nodiscard]] const std::string& self() const { return self_; }

  /// `body` followed by its trailer, into `out`; the sequence number advances.
  void seal(const std::string& channel, std::span<const std::uint8_t> body,
            std::vector<std::uint8_t>& out);

  /// Verifies a datagram received on `channel` from one of `senders`: the trailer's form,
  /// the sender, the tag, then the sequence number (only a verified one moves it). On
  /// kAccepted, `sender` and `body_size` say who sent it and how many bytes precede the
  /// trailer. Counts nothing: the caller counts the final verdict (count()).
  AuthVerdict open(const std::string& channel, const std::uint8_t* data, std::size_t size,
                   const std::vector<std::string>& senders, std::string& sender,
                   std::size_t& body_size);

  void count(const std::string& channel, AuthVerdict v) { by_channel_[channel].count(v); }
  /// One datagram counted accepted turned out malformed once decoded.
  void recount_as_malformed(const std::string& channel) {
    auto& c = by_channel_[channel].by_verdict;
    auto& accepted = c[static_cast<std::size_t>(AuthVerdict::kAccepted)];
    if (accepted > 0) --accepted;
    ++c[static_cast<std::size_t>(AuthVerdict::kMalformed)];
  }
  [[nodiscard]] const std::map<std::string, AuthCounters>& counters() const { return by_channel_; }
  [[nodiscard]] AuthCounters totals() const;
  /// "control.accepted", "control.malformed", ... over every channel, for heartbeats.
  void append_counters(CounterList& out) const;

 private:
  AesCmac* mac_of(const std::string& sender);  // nullptr: no key for it
  CmacTag tag(AesCmac& mac, const std::string& channel, const std::uint8_t* data,
              std::size_t signed_bytes);

  std::string self_;
  ControlKeys keys_;
  std::map<std::string, AesCmac> macs_;  // one keyed context per sender
  std::uint64_t next_seq_ = 1;           // a fresh key per run: no earlier run to outrun
  std::map<std::pair<std::string, std::string>, std::uint64_t> last_seq_;  // (sender, channel)
  std::map<std::string, AuthCounters> by_channel_;
  std::vector<std::uint8_t> scratch_;  // channel | 0 | signed bytes, reused
};

}  // namespace ncs::transport
