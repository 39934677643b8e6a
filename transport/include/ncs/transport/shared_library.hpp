// Shared libraries opened with dlopen on first use: for the C libraries (Cyclone DDS,
// OpenSSL) most ncs processes never call, so that they do not pay for loading them.
#pragma once

#include <string>

namespace ncs::transport {

/// One dlopen'ed library: closed on destruction unless keep_loaded() was called (once the
/// caller holds pointers into it). Every failure throws std::runtime_error naming `what`,
/// the library and dlerror().
class SharedLibrary {
 public:
  /// dlopen(soname, RTLD_NOW | RTLD_GLOBAL): what the library loads itself sees its
  /// symbols, as when an executable links it.
  SharedLibrary(const char* soname, const char* what);
  ~SharedLibrary();
  SharedLibrary(const SharedLibrary&) = delete;
  SharedLibrary& operator=(const SharedLibrary&) = delete;

  /// The address of `name`; throws when the library lacks it.
  [[nodiscard]] void* symbol(const char* name) const;
  /// Leaves the library loaded for the rest of the process.
  void keep_loaded() noexcept { handle_ = nullptr; }

 private:
  void* handle_;
  const char* soname_;
  const char* what_;
};

/// The file the library holding `address` was loaded from (dladdr); throws.
std::string shared_library_file(const void* address, const char* what);

}  // namespace ncs::transport
