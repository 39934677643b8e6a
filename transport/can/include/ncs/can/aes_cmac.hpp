// Forwarding header: AES-128-CMAC moved to ncs/transport/aes_cmac.hpp, shared by SecOC on
// CAN and the authenticated LCM control plane.
#pragma once

#include "ncs/transport/aes_cmac.hpp"

namespace ncs::can {

using ::ncs::transport::AesCmac;
using ::ncs::transport::AesKey;
using ::ncs::transport::CmacTag;
using ::ncs::transport::parse_key_text;
using ::ncs::transport::read_key_file;

}  // namespace ncs::can
