#include "ncs/dds/entity.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <new>
#include <utility>

namespace ncs::dds {

DdsError::DdsError(std::string_view what, dds_return_t code)
    : std::runtime_error(fmt::format("{}: {} ({})", what, dds_strretcode(code), code)),
      code_(code) {}

dds_return_t check(dds_return_t ret, std::string_view what) {
  if (ret < 0) throw DdsError(what, ret);
  return ret;
}

Entity::Entity(dds_entity_t handle, std::string_view what)
    : handle_(check(handle, what)), what_(what) {}

Entity::Entity(Entity&& other) noexcept
    : handle_(std::exchange(other.handle_, 0)), what_(std::move(other.what_)) {}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    reset();
    handle_ = std::exchange(other.handle_, 0);
    what_ = std::move(other.what_);
  }
  return *this;
}

void Entity::reset() noexcept {
  if (handle_ <= 0) return;
  const dds_return_t rc = dds_delete(handle_);
  // Deleting a child after its parent is gone is DDS_RETCODE_BAD_PARAMETER (already deleted
  // with the parent): that is the expected order for, e.g., a domain torn down first.
  if (rc < 0 && rc != DDS_RETCODE_BAD_PARAMETER && rc != DDS_RETCODE_ALREADY_DELETED) {
    std::fprintf(stderr, "ncs::dds: dds_delete(%s): %s\n", what_.c_str(), dds_strretcode(rc));
  }
  handle_ = 0;
}

QosPtr make_qos() {
  dds_qos_t* q = dds_create_qos();
  if (q == nullptr) throw std::bad_alloc();
  return QosPtr(q);
}

ListenerPtr make_listener(void* arg) {
  dds_listener_t* l = dds_create_listener(arg);
  if (l == nullptr) throw std::bad_alloc();
  return ListenerPtr(l);
}

}  // namespace ncs::dds
