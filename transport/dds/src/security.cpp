#include "ncs/dds/security.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace ncs::dds {

namespace fs = std::filesystem;

namespace {

// Runs `openssl args...` with its output on stderr only when it fails.
void openssl(const std::vector<std::string>& args, const std::string& what) {
  std::vector<std::string> full{"openssl"};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  int err[2];
  if (::pipe2(err, O_CLOEXEC) != 0)
    throw std::runtime_error(fmt::format("{}: pipe2: {}", what, std::strerror(errno)));
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(fmt::format("{}: fork: {}", what, std::strerror(errno)));
  if (pid == 0) {
    ::dup2(err[1], STDERR_FILENO);
    ::dup2(err[1], STDOUT_FILENO);
    ::execvp("openssl", argv.data());
    ::_exit(127);
  }
  ::close(err[1]);
  std::string output;
  char buf[512];
  ssize_t n;
  while ((n = ::read(err[0], buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR))
    if (n > 0) output.append(buf, static_cast<std::size_t>(n));
  ::close(err[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(fmt::format(
        "{}: `{}` failed{}: {}", what, fmt::join(full, " "),
        WIFEXITED(status) && WEXITSTATUS(status) == 127 ? " (openssl not found)" : "", output));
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
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&dds_create_participant), &info) == 0 ||
      info.dli_fname == nullptr)
    throw std::runtime_error("DDS Security: cannot locate libddsc (dladdr)");
  const fs::path lib_dir = fs::path(info.dli_fname).parent_path();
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
  openssl({"ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", ca_key_}, "CA key");
  openssl({"req", "-x509", "-new", "-key", ca_key_, "-out", ca_cert_, "-days", "1", "-subj",
           "/CN=" + ca_name, "-addext", "basicConstraints=critical,CA:TRUE"},
          "CA certificate");
  // One CA signs identities and permissions alike.
  fs::copy_file(ca_cert_, d / "permissions_ca.pem");
  const std::string xml = (d / "governance.xml").string();
  write_file(xml, governance_xml());
  openssl({"smime", "-sign", "-in", xml, "-text", "-out", governance_, "-signer", ca_cert_,
           "-inkey", ca_key_},
          "governance signature");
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
  const std::string csr = (d / (name + ".csr")).string();
  openssl({"ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", s.identity_key},
          "identity key of " + name);
  openssl({"req", "-new", "-key", s.identity_key, "-out", csr, "-subj", "/CN=" + name},
          "certificate request of " + name);
  openssl({"x509", "-req", "-in", csr, "-CA", ca_cert_, "-CAkey", ca_key_, "-CAcreateserial",
           "-out", s.identity_cert, "-days", "1"},
          "identity certificate of " + name);
  const std::string xml = (d / (name + "_permissions.xml")).string();
  write_file(xml, permissions_xml(name));
  openssl({"smime", "-sign", "-in", xml, "-text", "-out", s.permissions, "-signer", ca_cert_,
           "-inkey", ca_key_},
          "permissions signature of " + name);
  return s;
}

}  // namespace ncs::dds
