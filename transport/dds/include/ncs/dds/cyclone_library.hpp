// Cyclone DDS's C library, loaded when a process first calls it: a process without a DDS
// link (`ncs design`, `ncs sim`, every LCM or CAN node) does not pay its start-up.
#pragma once

#include <string>

namespace ncs::dds {

/// Loads libddsc once per process and resolves every dds_* function ncs calls; throws
/// std::runtime_error naming the library and what failed. Every dds_* call goes through it.
void load_cyclone_dds();

/// The file libddsc was loaded from (loading it first).
std::string cyclone_dds_library_file();

/// Whether load_cyclone_dds has succeeded in this process: false until the first dds_* call
/// through these forwards (a binary that also links libddsc itself may have it mapped).
bool cyclone_dds_is_loaded() noexcept;

}  // namespace ncs::dds
