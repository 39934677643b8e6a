// Bytes handed to a child process in a sealed anonymous file: nothing can change them.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "ncs/transport/file_descriptor.hpp"

namespace ncs::transport {

/// `bytes` in a memfd named `name`, close-on-exec, sealed against writing, growing and
/// shrinking and against further seals: unlike a file in the run directory, no process can
/// change it after this returns, and it needs no clean-up. Throws std::system_error naming
/// the call.
FileDescriptor sealed_memory_file(std::string_view name, std::string_view bytes);

/// The contents of `fd`, refused (std::runtime_error naming `what`) unless it is a memfd
/// sealed as sealed_memory_file seals it and at most `max_bytes` long.
std::string read_sealed_memory_file(int fd, std::size_t max_bytes, std::string_view what);

}  // namespace ncs::transport
