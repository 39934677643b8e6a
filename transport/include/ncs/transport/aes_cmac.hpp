// AES-128-CMAC (RFC 4493, NIST SP 800-38B) through OpenSSL 3's EVP_MAC "CMAC": SecOC on CAN
// and the authenticated LCM control plane share it.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace ncs::transport {

using AesKey = std::array<std::uint8_t, 16>;
using CmacTag = std::array<std::uint8_t, 16>;

/// Reads a 128-bit key from `path`: 32 hex digits, optionally with whitespace and '#'
/// comment lines. Throws std::runtime_error naming the file on anything else.
AesKey read_key_file(const std::string& path);
/// The same from `text`; errors start with `where` (e.g. "key file F").
AesKey parse_key_text(std::string_view text, const std::string& where);

/// One keyed CMAC context, reused for every tag. Not thread-safe.
class AesCmac {
 public:
  explicit AesCmac(const AesKey& key);
  ~AesCmac();
  AesCmac(AesCmac&&) noexcept;
  AesCmac& operator=(AesCmac&&) noexcept;
  AesCmac(const AesCmac&) = delete;
  AesCmac& operator=(const AesCmac&) = delete;

  /// The full 128-bit tag of `message`.
  CmacTag tag(std::span<const std::uint8_t> message);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ncs::transport
