// A throw-away PKI for DDS Security, so a user need not learn one to secure a run: a CA,
// per-participant identity certificates, and governance and permissions documents signed
// (S/MIME) by the CA, all made with OpenSSL's X509 and PKCS#7 API.
#pragma once

#include <string>

#include "ncs/dds/participant.hpp"

namespace ncs::dds {

/// Where Cyclone's builtin security plugins (libdds_security_{auth,ac,crypto}.so) are:
/// beside libddsc or in its Debian subdirectory libddsc0debian. Throws when not found.
std::string security_plugin_directory();

class ThrowAwayPki {
 public:
  /// Creates `directory` (it must not exist yet, or be empty) with a new EC P-256 CA
  /// "CN=<ca_name>" valid for one day, and the governance document: join access control
  /// on, unauthenticated participants refused, discovery and data encrypted, read and write
  /// access control on every topic. Throws std::runtime_error naming the failed step.
  ThrowAwayPki(std::string directory, std::string ca_name = "ncs throw-away CA");

  /// A key and certificate "CN=<name>" signed by this CA, and permissions for it (publish
  /// and subscribe every topic on domains 0..230, the most DDS Security admits) signed by this CA.
  /// Files NAME_*.pem/p7s, the layout security_from_environment() reads. Idempotent per name.
  SecurityFiles identity(const std::string& name) const;

  [[nodiscard]] const std::string& directory() const { return dir_; }

 private:
  std::string dir_;
  std::string ca_cert_, ca_key_, governance_;
  std::string plugins_;
};

}  // namespace ncs::dds
