#include "ncs/transport/aes_cmac.hpp"

#include <fmt/format.h>
#include <openssl/core_names.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/params.h>

#include <cctype>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace ncs::transport {

namespace {

[[noreturn]] void throw_openssl(const char* what) {
  const unsigned long err = ERR_get_error();
  char buf[256] = "no OpenSSL error queued";
  if (err != 0) ERR_error_string_n(err, buf, sizeof buf);
  throw std::runtime_error(fmt::format("AES-CMAC: {} failed: {}", what, buf));
}

}  // namespace

AesKey read_key_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("key file {}: cannot be read", path));
  std::ostringstream text;
  text << in.rdbuf();
  return parse_key_text(text.str(), "key file " + path);
}

AesKey parse_key_text(std::string_view text, const std::string& where) {
  std::istringstream in{std::string(text)};
  std::string hex, line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    for (const char c : line) {
      if (std::isspace(static_cast<unsigned char>(c))) continue;
      if (!std::isxdigit(static_cast<unsigned char>(c)))
        throw std::runtime_error(fmt::format("{}:{}: '{}' is not a hex digit", where, line_no, c));
      hex.push_back(c);
    }
  }
  if (hex.size() != 32)
    throw std::runtime_error(
        fmt::format("{}: expected 32 hex digits (an AES-128 key), got {}", where, hex.size()));
  AesKey key{};
  for (std::size_t i = 0; i < key.size(); ++i)
    key[i] = static_cast<std::uint8_t>(std::stoi(hex.substr(2 * i, 2), nullptr, 16));
  return key;
}

struct AesCmac::Impl {
  EVP_MAC* mac = nullptr;
  EVP_MAC_CTX* ctx = nullptr;
  ~Impl() {
    EVP_MAC_CTX_free(ctx);
    EVP_MAC_free(mac);
  }
};

AesCmac::AesCmac(const AesKey& key) : impl_(std::make_unique<Impl>()) {
  impl_->mac = EVP_MAC_fetch(nullptr, "CMAC", nullptr);
  if (impl_->mac == nullptr) throw_openssl("EVP_MAC_fetch(CMAC)");
  impl_->ctx = EVP_MAC_CTX_new(impl_->mac);
  if (impl_->ctx == nullptr) throw_openssl("EVP_MAC_CTX_new");
  char cipher[] = "AES-128-CBC";
  const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_CIPHER, cipher, 0),
                               OSSL_PARAM_END};
  if (EVP_MAC_init(impl_->ctx, key.data(), key.size(), params) != 1)
    throw_openssl("EVP_MAC_init(AES-128-CBC)");
}

AesCmac::~AesCmac() = default;
AesCmac::AesCmac(AesCmac&&) noexcept = default;
AesCmac& AesCmac::operator=(AesCmac&&) noexcept = default;

CmacTag AesCmac::tag(std::span<const std::uint8_t> message) {
  // A null key restarts the MAC with the key already set (cheaper than a new context).
  if (EVP_MAC_init(impl_->ctx, nullptr, 0, nullptr) != 1) throw_openssl("EVP_MAC_init(restart)");
  if (EVP_MAC_update(impl_->ctx, message.data(), message.size()) != 1)
    throw_openssl("EVP_MAC_update");
  CmacTag out{};
  std::size_t len = 0;
  if (EVP_MAC_final(impl_->ctx, out.data(), &len, out.size()) != 1 || len != out.size())
    throw_openssl("EVP_MAC_final");
  return out;
}

}  // namespace ncs::transport
