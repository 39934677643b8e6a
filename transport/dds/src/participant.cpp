#include "ncs/dds/participant.hpp"

#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "ncs/dds/security.hpp"

namespace ncs::dds {

namespace {

std::mutex registry_mutex;
std::map<dds_domainid_t, std::weak_ptr<Domain>>& domains() {
  static std::map<dds_domainid_t, std::weak_ptr<Domain>> registry;
  return registry;
}
std::map<dds_domainid_t, std::weak_ptr<Participant>>& participants() {
  static std::map<dds_domainid_t, std::weak_ptr<Participant>> registry;
  return registry;
}

std::string file_uri(const std::string& path) { return "file:" + path; }

}  // namespace

Domain::Domain(dds_domainid_t id, std::string config_xml)
    : id_(id),
      config_xml_(std::move(config_xml)),
      domain_(dds_create_domain(id, config_xml_.c_str()),
              fmt::format("dds_create_domain(domain {})", id)) {}

std::shared_ptr<Domain> Domain::open(dds_domainid_t id, const NetworkConfig& network) {
  std::string xml = cyclone_config_xml(network);
  const std::lock_guard lock(registry_mutex);
  if (auto existing = domains()[id].lock()) {
    if (existing->config_xml() != xml)
      throw std::runtime_error(fmt::format(
          "DDS domain {} is already open in this process with another configuration", id));
    return existing;
  }
  auto d = std::make_shared<Domain>(id, std::move(xml));
  domains()[id] = d;
  return d;
}

Participant::Participant(std::shared_ptr<Domain> domain, const SecurityFiles& security)
    : domain_(std::move(domain)) {
  QosPtr qos = make_qos();
  if (security.enabled()) {
    // The builtin plugins of the DDS Security specification, configured through participant
    // properties (so one process can hold a secured and an unsecured participant).
    const auto lib = [&](const char* name) {
      return security.plugin_directory.empty() ? std::string(name)
                                               : (std::filesystem::path(security.plugin_directory) /
                                                  (std::string("lib") + name + ".so"))
                                                     .string();
    };
    dds_qset_prop(qos.get(), "dds.sec.auth.library.path", lib("dds_security_auth").c_str());
    dds_qset_prop(qos.get(), "dds.sec.auth.library.init", "init_authentication");
    dds_qset_prop(qos.get(), "dds.sec.auth.library.finalize", "finalize_authentication");
    dds_qset_prop(qos.get(), "dds.sec.crypto.library.path", lib("dds_security_crypto").c_str());
    dds_qset_prop(qos.get(), "dds.sec.crypto.library.init", "init_crypto");
    dds_qset_prop(qos.get(), "dds.sec.crypto.library.finalize", "finalize_crypto");
    dds_qset_prop(qos.get(), "dds.sec.access.library.path", lib("dds_security_ac").c_str());
    dds_qset_prop(qos.get(), "dds.sec.access.library.init", "init_access_control");
    dds_qset_prop(qos.get(), "dds.sec.access.library.finalize", "finalize_access_control");
    dds_qset_prop(qos.get(), "dds.sec.auth.identity_ca", file_uri(security.identity_ca).c_str());
    dds_qset_prop(qos.get(), "dds.sec.auth.identity_certificate",
                  file_uri(security.identity_cert).c_str());
    dds_qset_prop(qos.get(), "dds.sec.auth.private_key", file_uri(security.identity_key).c_str());
    dds_qset_prop(qos.get(), "dds.sec.access.permissions_ca",
                  file_uri(security.permissions_ca).c_str());
    dds_qset_prop(qos.get(), "dds.sec.access.governance", file_uri(security.governance).c_str());
    dds_qset_prop(qos.get(), "dds.sec.access.permissions", file_uri(security.permissions).c_str());
  }
  participant_ = Entity(dds_create_participant(domain_->id(), qos.get(), nullptr),
                        fmt::format("dds_create_participant(domain {}{})", domain_->id(),
                                    security.enabled() ? ", secured" : ""));
}

SecurityFiles security_from_environment() {
  SecurityFiles s;
  const char* dir = std::getenv("NCS_DDS_SECURITY_DIR");
  if (dir == nullptr || *dir == '\0') return s;
  const char* id = std::getenv("NCS_DDS_IDENTITY");
  if (id == nullptr || *id == '\0')
    throw std::runtime_error("NCS_DDS_SECURITY_DIR is set but NCS_DDS_IDENTITY is not");
  const std::filesystem::path d(dir);
  s.identity_ca = (d / "identity_ca.pem").string();
  s.permissions_ca = (d / "permissions_ca.pem").string();
  s.governance = (d / "governance.p7s").string();
  s.identity_cert = (d / (std::string(id) + "_cert.pem")).string();
  s.identity_key = (d / (std::string(id) + "_key.pem")).string();
  s.permissions = (d / (std::string(id) + "_permissions.p7s")).string();
  for (const auto* f : {&s.identity_ca, &s.permissions_ca, &s.governance, &s.identity_cert,
                        &s.identity_key, &s.permissions}) {
    if (!std::filesystem::exists(*f))
      throw std::runtime_error(fmt::format("DDS security file {} does not exist", *f));
  }
  const char* plugins = std::getenv("NCS_DDS_SECURITY_PLUGINS");
  s.plugin_directory =
      plugins != nullptr && *plugins != '\0' ? plugins : security_plugin_directory();
  return s;
}

std::shared_ptr<Participant> process_participant(dds_domainid_t id) {
  {
    const std::lock_guard lock(registry_mutex);
    if (auto p = participants()[id].lock()) return p;
  }
  auto domain = Domain::open(id, network_from_environment());
  auto p = std::make_shared<Participant>(std::move(domain), security_from_environment());
  const std::lock_guard lock(registry_mutex);
  participants()[id] = p;
  return p;
}

}  // namespace ncs::dds
