#include "ncs/transport/shared_library.hpp"

#include <dlfcn.h>
#include <fmt/format.h>

#include <stdexcept>

namespace ncs::transport {

namespace {

const char* last_dl_error(const char* otherwise) {
  const char* why = ::dlerror();
  return why != nullptr ? why : otherwise;
}

}  // namespace

SharedLibrary::SharedLibrary(const char* soname, const char* what)
    : handle_(::dlopen(soname, RTLD_NOW | RTLD_GLOBAL)), soname_(soname), what_(what) {
  if (handle_ == nullptr)
    throw std::runtime_error(
        fmt::format("{}: cannot load {}: {}", what, soname, last_dl_error("no reason given")));
}

SharedLibrary::~SharedLibrary() {
  if (handle_ != nullptr) ::dlclose(handle_);
}

void* SharedLibrary::symbol(const char* name) const {
  static_cast<void>(::dlerror());
  void* address = ::dlsym(handle_, name);
  if (address == nullptr)
    throw std::runtime_error(fmt::format("{}: {} has no {} ({}): another version?", what_, soname_,
                                         name, last_dl_error("a null symbol")));
  return address;
}

std::string shared_library_file(const void* address, const char* what) {
  Dl_info info{};
  if (::dladdr(address, &info) == 0 || info.dli_fname == nullptr)
    throw std::runtime_error(fmt::format("{}: cannot locate the library's file (dladdr)", what));
  return info.dli_fname;
}

}  // namespace ncs::transport
