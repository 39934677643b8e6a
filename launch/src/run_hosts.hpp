// The run's places: [hosts] as network namespaces, the [dds] security PKI, and each child's
// environment to match. Parts of the launcher, each with one job.
#pragma once

#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"
#include "ncs/dds/hosts.hpp"

namespace ncs {

/// [hosts]: one network namespace per host for `processes`, joined by a bridge in the
/// launcher's own private namespace; the launcher's DDS is pointed at the bridge. Prints
/// each host on `err`. Throws std::runtime_error saying why the hosts cannot be made.
std::unique_ptr<dds::HostNetwork> build_run_hosts(const Scenario& scenario,
                                                  const std::vector<std::string>& processes,
                                                  std::ostream& err);

/// [dds] security = true: a throw-away CA and an identity for every process and for the
/// launcher's mirrors in RUN_DIR/pki, and the launcher's own NCS_DDS_* environment.
/// Returns the PKI's directory.
std::string make_run_pki(const std::string& run_dir, const std::vector<std::string>& processes,
                         std::ostream& err);

/// The launcher's environment for process `name`, with its host's interface (hosts may be
/// null) and its own DDS identity (pki_dir empty: none) in place of the launcher's, and
/// none of the variables that name what the launcher hands a child out of band
/// (protocol.hpp: the control keys' descriptor or file, the design's descriptor).
std::vector<std::string> child_environment(const std::string& name, const dds::HostNetwork* hosts,
                                           const std::string& pki_dir);

}  // namespace ncs
