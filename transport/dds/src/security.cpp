// ThrowAwayPki: a CA, identities and signed governance and permissions through OpenSSL's API.
#include "ncs/dds/security.hpp"

#include <fmt/format.h>
#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>

#include "ncs/dds/cyclone_library.hpp"

namespace ncs::dds {

namespace fs = std::filesystem;

namespace {

// The PKI through OpenSSL's API (no openssl command line at run time). Every failure names
// its step and OpenSSL's reason.
[[noreturn]] void fail(const std::string& what) {
  std::string reasons;
  for (unsigned long e; (e = ERR_get_error()) != 0;) {
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    reasons += reasons.empty() ? buf : std::string("; ") + buf;
  }
  throw std::runtime_error(
      fmt::format("DDS Security: {}: {}", what, reasons.empty() ? "OpenSSL failed" : reasons));
}

template <typename T>
T* check(T* p, const std::string& what) {
  if (p == nullptr) fail(what);
  return p;
}

void check(int ok, const std::string& what) {
  if (ok <= 0) fail(what);
}

struct Free {
  void operator()(EVP_PKEY* p) const noexcept { EVP_PKEY_free(p); }
  void operator()(X509* p) const noexcept { X509_free(p); }
  void operator()(X509_EXTENSION* p) const noexcept { X509_EXTENSION_free(p); }
  void operator()(BIO* p) const noexcept { BIO_free_all(p); }
  void operator()(PKCS7* p) const noexcept { PKCS7_free(p); }
};
using Key = std::unique_ptr<EVP_PKEY, Free>;
using Certificate = std::unique_ptr<X509, Free>;
using Bio = std::unique_ptr<BIO, Free>;

// An EC P-256 key, written as PEM to `path` (in the PKI's private directory).
Key new_key(const std::string& path, const std::string& what) {
  Key key(check(EVP_EC_gen("P-256"), what + " (EC P-256 key)"));
  const Bio out(check(BIO_new_file(path.c_str(), "w"), fmt::format("{} (open {})", what, path)));
  check(PEM_write_bio_PrivateKey(out.get(), key.get(), nullptr, nullptr, 0, nullptr, nullptr),
        fmt::format("{} (write {})", what, path));
  return key;
}

// A certificate for "CN=<subject>", valid from now for one day, signed (SHA-256) by
// `issuer_key`; self-signed, and a CA, when `issuer` is null.
Certificate new_certificate(const std::string& subject, EVP_PKEY* key, X509* issuer,
                            EVP_PKEY* issuer_key, const std::string& what) {
  Certificate cert(check(X509_new(), what));
  check(X509_set_version(cert.get(), X509_VERSION_3), what);
  // A random positive 63-bit serial: issuer and serial name a certificate.
  unsigned char bytes[8];
  check(RAND_bytes(bytes, sizeof bytes), what + " (serial)");
  std::uint64_t serial = 0;
  for (const unsigned char b : bytes) serial = (serial << 8) | b;
  check(ASN1_INTEGER_set_uint64(X509_get_serialNumber(cert.get()), serial >> 1), what);
  check(X509_gmtime_adj(X509_getm_notBefore(cert.get()), 0), what);
  check(X509_gmtime_adj(X509_getm_notAfter(cert.get()), 24L * 3600), what);
  X509_NAME* name = X509_get_subject_name(cert.get());
  check(X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8,
                                   reinterpret_cast<const unsigned char*>(subject.c_str()), -1, -1,
                                   0),
        what + " (subject)");
  check(X509_set_issuer_name(cert.get(), issuer != nullptr ? X509_get_subject_name(issuer) : name),
        what + " (issuer)");
  check(X509_set_pubkey(cert.get(), key), what);
  if (issuer == nullptr) {
    const std::unique_ptr<X509_EXTENSION, Free> ca(
        check(X509V3_EXT_conf_nid(nullptr, nullptr, NID_basic_constraints, "critical,CA:TRUE"),
              what + " (basicConstraints)"));
    check(X509_add_ext(cert.get(), ca.get(), -1), what + " (basicConstraints)");
  }
  check(X509_sign(cert.get(), issuer_key, EVP_sha256()), what + " (signature)");
  return cert;
}

void write_certificate(X509* cert, const std::string& path, const std::string& what) {
  const Bio out(check(BIO_new_file(path.c_str(), "w"), fmt::format("{} (open {})", what, path)));
  check(PEM_write_bio_X509(out.get(), cert), fmt::format("{} (write {})", what, path));
}

// `text` signed by the CA as S/MIME (detached, text/plain), as `openssl smime -sign -text`
// writes it. PKCS#7 rather than CMS: Cyclone's access-control plugin reads it with
// SMIME_read_PKCS7 and PKCS7_verify.
void write_signed(const std::string& text, X509* signer, EVP_PKEY* key, const std::string& path,
                  const std::string& what) {
  const Bio in(check(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())), what));
  const int flags = PKCS7_DETACHED | PKCS7_TEXT | PKCS7_STREAM;
  const std::unique_ptr<PKCS7, Free> p7(
      check(PKCS7_sign(signer, key, nullptr, in.get(), flags), what));
  const Bio out(check(BIO_new_file(path.c_str(), "w"), fmt::format("{} (open {})", what, path)));
  check(SMIME_write_PKCS7(out.get(), p7.get(), in.get(), flags),
        fmt::format("{} (write {})", what, path));
}

Key read_key(const std::string& path, const std::string& what) {
  const Bio in(check(BIO_new_file(path.c_str(), "r"), fmt::format("{} (open {})", what, path)));
  return Key(check(PEM_read_bio_PrivateKey(in.get(), nullptr, nullptr, nullptr),
                   fmt::format("{} (read {})", what, path)));
}

Certificate read_certificate(const std::string& path, const std::string& what) {
  const Bio in(check(BIO_new_file(path.c_str(), "r"), fmt::format("{} (open {})", what, path)));
  return Certificate(check(PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr),
                           fmt::format("{} (read {})", what, path)));
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) throw std::runtime_error(fmt::format("cannot write {}", path));
}

const char* const kDomains = "<domains><id_range><min>0</min><max>230</max></id_range></domains>";

std::string governance_xml() {
  return fmt::format(
      R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      {}
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)",
      kDomains);
}

std::string permissions_xml(const std::string& name) {
  return fmt::format(
      R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{0}_grant">
      <subject_name>CN={0}</subject_name>
      <validity><not_before>2000-01-01T00:00:00</not_before><not_after>2100-01-01T00:00:00</not_after></validity>
      <allow_rule>
        {1}
        <publish><topics><topic>*</topic></topics></publish>
        <subscribe><topics><topic>*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
)",
      name, kDomains);
}

bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  for (const char c : n)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') return false;
  return true;
}

}  // namespace

std::string security_plugin_directory() {
  const fs::path lib_dir = fs::path(cyclone_dds_library_file()).parent_path();
  for (const fs::path& d : {lib_dir / "libddsc0debian", lib_dir}) {
    if (fs::exists(d / "libdds_security_auth.so")) return d.string();
  }
  throw std::runtime_error(fmt::format(
      "DDS Security: libdds_security_auth.so is neither in {} nor in its libddsc0debian/",
      lib_dir.string()));
}

ThrowAwayPki::ThrowAwayPki(std::string directory, std::string ca_name)
    : dir_(std::move(directory)), plugins_(security_plugin_directory()) {
  fs::create_directories(dir_);
  if (!fs::is_empty(dir_))
    throw std::runtime_error(fmt::format("DDS Security: {} is not empty", dir_));
  fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::replace);  // private keys
  const fs::path d(dir_);
  ca_key_ = (d / "ca_key.pem").string();
  ca_cert_ = (d / "identity_ca.pem").string();
  governance_ = (d / "governance.p7s").string();
  const Key key = new_key(ca_key_, "CA key");
  const Certificate cert =
      new_certificate(ca_name, key.get(), nullptr, key.get(), "CA certificate");
  write_certificate(cert.get(), ca_cert_, "CA certificate");
  // One CA signs identities and permissions alike.
  fs::copy_file(ca_cert_, d / "permissions_ca.pem");
  const std::string xml = governance_xml();
  write_file((d / "governance.xml").string(), xml);
  write_signed(xml, cert.get(), key.get(), governance_, "governance signature");
}

SecurityFiles ThrowAwayPki::identity(const std::string& name) const {
  if (!valid_name(name))
    throw std::invalid_argument(
        fmt::format("DDS Security identity '{}': letters, digits, _ and -", name));
  const fs::path d(dir_);
  SecurityFiles s;
  s.identity_ca = ca_cert_;
  s.permissions_ca = (d / "permissions_ca.pem").string();
  s.governance = governance_;
  s.identity_key = (d / (name + "_key.pem")).string();
  s.identity_cert = (d / (name + "_cert.pem")).string();
  s.permissions = (d / (name + "_permissions.p7s")).string();
  s.plugin_directory = plugins_;
  if (fs::exists(s.permissions)) return s;
  const Key ca_key = read_key(ca_key_, "CA key");
  const Certificate ca = read_certificate(ca_cert_, "CA certificate");
  const Key key = new_key(s.identity_key, "identity key of " + name);
  const Certificate cert =
      new_certificate(name, key.get(), ca.get(), ca_key.get(), "identity certificate of " + name);
  write_certificate(cert.get(), s.identity_cert, "identity certificate of " + name);
  const std::string xml = permissions_xml(name);
  write_file((d / (name + "_permissions.xml")).string(), xml);
  write_signed(xml, ca.get(), ca_key.get(), s.permissions, "permissions signature of " + name);
  return s;
}

}  // namespace ncs::dds
