// A Cyclone domain created with the run's generated configuration, and the participants in it.
#pragma once

#include <dds/dds.h>

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "ncs/dds/config.hpp"
#include "ncs/dds/entity.hpp"

namespace ncs::dds {

/// One dds_create_domain(id, xml) per process and id; shared by the participants in it.
class Domain {
 public:
  /// The process's domain `id`, created with `network`'s configuration on first use. Throws
  /// when the id is already open with a different configuration, or Cyclone refuses it.
  static std::shared_ptr<Domain> open(dds_domainid_t id, const NetworkConfig& network);

  Domain(dds_domainid_t id, std::string config_xml);
  [[nodiscard]] dds_domainid_t id() const { return id_; }
  [[nodiscard]] const std::string& config_xml() const { return config_xml_; }

 private:
  dds_domainid_t id_;
  std::string config_xml_;
  Entity domain_;
};

/// DDS Security settings of a participant (file paths; empty `identity_ca` = no security).
struct SecurityFiles {
  std::string identity_ca;       ///< CA certificate (PEM) that signed every identity
  std::string identity_cert;     ///< this participant's certificate (PEM)
  std::string identity_key;      ///< its private key (PEM)
  std::string permissions_ca;    ///< CA certificate that signed governance and permissions
  std::string governance;        ///< signed governance document (S/MIME)
  std::string permissions;       ///< signed permissions document (S/MIME)
  std::string plugin_directory;  ///< where libdds_security_{auth,ac,crypto}.so are
  [[nodiscard]] bool enabled() const { return !identity_ca.empty(); }
};

/// A domain participant; keeps its Domain alive.
class Participant {
 public:
  explicit Participant(std::shared_ptr<Domain> domain, const SecurityFiles& security = {});
  [[nodiscard]] dds_entity_t get() const { return participant_.get(); }
  [[nodiscard]] const Domain& domain() const { return *domain_; }

 private:
  std::shared_ptr<Domain> domain_;
  Entity participant_;
};

/// The participant this process's channels share on domain `id` (network and security from
/// the environment: network_from_environment(), security_from_environment()).
std::shared_ptr<Participant> process_participant(dds_domainid_t id);

/// NCS_DDS_SECURITY_DIR, when set: a directory with identity_ca.pem, permissions_ca.pem,
/// governance.p7s and, per process, NAME_cert.pem, NAME_key.pem, NAME_permissions.p7s, where
/// NAME is NCS_DDS_IDENTITY (ThrowAwayPki's layout); the plugins from NCS_DDS_SECURITY_PLUGINS
/// or security_plugin_directory(). Empty (no security) when NCS_DDS_SECURITY_DIR is unset.
SecurityFiles security_from_environment();

}  // namespace ncs::dds
